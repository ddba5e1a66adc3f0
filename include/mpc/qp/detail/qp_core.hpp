// The algorithm of mpc::QpSolver (see <mpc/qp/qp_solver.hpp> for the method
// and the contract), written once per scalar type on run-time-sized views of
// storage that the solver owns. QpSolver<Scalar, NumVars, MaxRows> holds the
// matrices, fixed-size where they fit, and points a QpCore at them; every
// size of solver then runs the same compiled code. A planner instantiates
// two solvers per horizon, and a program often several horizons: compiling
// this code once instead of per size cuts the compile time of each further
// planner by 60 %, at no measurable cost at run time (sizes were run-time
// values inside the loops already; README, Performance).
#pragma once

#include <mpc/detail/dense.hpp>
#include <mpc/qp/detail/gram_ldl.hpp>
#include <mpc/qp/detail/shared_block_product.hpp>
#include <mpc/qp/qp_types.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <new>
#include <type_traits>

namespace mpc::detail {

template <typename Scalar>
class QpCore {
 public:
  template <typename T>
  using VectorOf = Eigen::Map<Eigen::Matrix<T, Eigen::Dynamic, 1>>;
  using VectorMap = VectorOf<Scalar>;
  using MatrixMap = Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>;
  using IndexMap = VectorOf<int>;
  using SignMap = VectorOf<signed char>;

  QpCore() = default;
  QpCore(const QpCore&) = default;  // views still point at the source: bind() follows
  QpCore& operator=(const QpCore&) = delete;  // would copy through the views; see assign()

  /// Points every view at `storage` (QpSolver's Storage, sized n and m ≥ 1)
  /// and reads settings from `settings`. Called at construction and after a copy.
  template <typename Storage>
  void bind(Storage& storage, const QpSettings<Scalar>& settings, int n, int max_m);
  /// Takes the scalar state of `other`, whose storage the caller copies.
  void assign(const QpCore& other);

  template <typename DerivedH>
  QpStatus setHessian(const Eigen::MatrixBase<DerivedH>& hessian);
  template <typename DerivedF, typename DerivedL, typename DerivedU>
  QpStatus solve(const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
                 const Eigen::MatrixBase<DerivedU>& ub);
  template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
            typename DerivedLA, typename DerivedUA>
  QpStatus solve(const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
                 const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedA>& A,
                 const Eigen::MatrixBase<DerivedLA>& lA, const Eigen::MatrixBase<DerivedUA>& uA);
  template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
            typename DerivedLA, typename DerivedUA, typename DerivedD>
  QpStatus solve(const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
                 const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedA>& A,
                 const Eigen::MatrixBase<DerivedLA>& lA, const Eigen::MatrixBase<DerivedUA>& uA,
                 const Eigen::MatrixBase<DerivedD>& row_directions);
  /// The next solve starts from the active set in the storage's `warm`.
  void armWarmStart() { warm_pending_ = true; }

  const QpInfo<Scalar>& info() const { return info_; }
  int numVars() const { return n_; }
  int maxRows() const { return max_m_; }
  int numRows() const { return m_; }

 private:
  // The rows are read through two n×m column views, set by each solve: Aᵀ
  // (column k is row k of A) and H⁻¹Aᵀ. A view points into the caller's
  // matrix when its columns lie contiguously in memory (a row-major A, the
  // planner's case; supplied directions), valid for that call; otherwise at
  // the copy in at_ or hinv_at_. Copying 3N×m numbers twice per solve was a
  // fifth of a planner QP at N = 80.
  using ColumnsView = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>, 0,
                                 Eigen::OuterStride<>>;

  template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
            typename DerivedLA, typename DerivedUA>
  bool loadProblem(const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
                   const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedA>& A,
                   const Eigen::MatrixBase<DerivedLA>& lA,
                   const Eigen::MatrixBase<DerivedUA>& uA);
  template <typename Derived>
  void view(const Eigen::MatrixBase<Derived>& source, MatrixMap& copy, ColumnsView& columns);
  QpStatus fail(QpStatus status);
  QpStatus run(bool directions_given);
  QpStatus finish(QpStatus status);

  bool isEquality(int c) const;
  Scalar activeValue(int c, int sign) const;  // b: the bound held by side `sign`
  void findBlocks();  // the block-diagonal structure of H
  void findTwins();   // blocks of H that are equal
  // out = Mv for M = H or H⁻¹, given whole and reordered by block.
  template <typename DerivedV, typename DerivedOut>
  void multiplyByBlocks(const MatrixMap& whole, const MatrixMap& by_block,
                        const Eigen::MatrixBase<DerivedV>& v,
                        const Eigen::MatrixBase<DerivedOut>& out) const;
  void ensureDirection(int c);                // H⁻¹a for a general row, once per solve
  Scalar gram(int c1, int c2) const;          // a₁ᵀ H⁻¹ a₂ without signs
  Scalar normalValue(int c, const VectorMap& x) const;  // aᵀx
  void gramColumn(int c, int sign, VectorMap& column, Scalar& diagonal) const;
  void gramColumnAt(int position, VectorMap& column, Scalar& diagonal) const;
  bool tryAdd(int c, int sign, Scalar multiplier);
  void refactor();
  bool refactorIfStale();
  void removeAt(int position);
  void primalFromMultipliers();
  bool mostViolated(int& constraint, int& sign);

  // Set by bind(): the owner's settings and the sizes.
  const QpSettings<Scalar>* settings_ = nullptr;
  int n_ = 0;
  int max_m_ = 0;
  // Scalar state of the solves (assign() copies exactly these).
  int m_ = 0;
  bool hessian_ready_ = false;
  bool warm_pending_ = false;
  int iteration_limit_ = 0;  ///< settings.max_iterations, or the automatic cap
  int updates_since_rebuild_ = 0;  ///< factor updates since it was last built afresh
  int num_blocks_ = 1;
  QpInfo<Scalar> info_;
  GramLdl<Scalar> ldl_;  ///< views plus its own scalar state

  // Views of the storage. Cache: depends on H only.
  MatrixMap hessian_{nullptr, 0, 0};  ///< n×n, H: the lower triangle as given, mirrored
  MatrixMap hinv_{nullptr, 0, 0};     ///< n×n, H⁻¹; bound–bound Gram entries are its entries
  /// n×n: set-up scratch (the Cholesky factor L), then H with the variables
  /// reordered block by block, for Hx in the residuals.
  MatrixMap hessian_by_block_{nullptr, 0, 0};
  /// n×n: set-up scratch (L⁻¹), then H⁻¹ with the variables reordered block
  /// by block (order_), so that H⁻¹v costs Σ (block size)² instead of n².
  MatrixMap inverse_by_block_{nullptr, 0, 0};
  IndexMap order_{nullptr, 0};      ///< n, variables grouped by block, ascending within each
  IndexMap block_end_{nullptr, 0};  ///< one past each block's last position in order_
  IndexMap position_{nullptr, 0};   ///< n, each variable's position in order_
  IndexMap block_of_{nullptr, 0};   ///< n, each variable's block
  /// Per block: the next later block with the same H entries (−1: none), and
  /// whether an earlier one has them; such a group shares one H⁻¹ block.
  IndexMap next_twin_{nullptr, 0};
  SignMap has_earlier_twin_{nullptr, 0};

  // Problem data of the current solve.
  VectorMap f_{nullptr, 0}, lb_{nullptr, 0}, ub_{nullptr, 0};  ///< n each
  MatrixMap at_{nullptr, 0, 0};  ///< n×m, Aᵀ when A is not viewed in place
  ColumnsView rows_t_{nullptr, 0, 0, Eigen::OuterStride<>(1)};      ///< n×m, Aᵀ
  ColumnsView directions_{nullptr, 0, 0, Eigen::OuterStride<>(1)};  ///< n×m, H⁻¹Aᵀ
  VectorMap la_{nullptr, 0}, ua_{nullptr, 0};  ///< m each
  VectorMap row_norm_{nullptr, 0};             ///< m, ‖a_k‖
  MatrixMap hinv_at_{nullptr, 0, 0};           ///< n×m, H⁻¹a_k formed by the solver
  SignMap have_direction_{nullptr, 0};         ///< m, column k of hinv_at_ is valid

  // Workspace.
  VectorMap x_unc_{nullptr, 0};  ///< n, unconstrained minimiser −H⁻¹f
  mutable VectorMap gathered_{nullptr, 0}, product_{nullptr, 0};  ///< n each, multiplyByBlocks()
  VectorMap x_{nullptr, 0};             ///< n, current primal iterate
  VectorMap row_value_{nullptr, 0};     ///< m, A x
  VectorMap row_unc_{nullptr, 0};       ///< m, A x₀ (x₀ the unconstrained minimiser)
  IndexMap ws_constraint_{nullptr, 0};  ///< q, constraint number at each working-set position
  SignMap ws_sign_{nullptr, 0};         ///< q, side (+1 upper, −1 lower) at each position
  VectorMap lambda_star_{nullptr, 0};   ///< q, dual-feasible multipliers of the working set
  VectorMap lambda_{nullptr, 0};        ///< q, multipliers that make the working set active
  VectorMap column_{nullptr, 0};        ///< q, Gram column of a candidate constraint
  VectorMap direction_{nullptr, 0};     ///< q, dependence weights p (G p = column)
  SignMap active_{nullptr, 0};          ///< side of each constraint in the working set
  SignMap warm_{nullptr, 0};            ///< pending warm start

  // Solution.
  VectorMap bound_mult_{nullptr, 0};  ///< n
  VectorMap row_mult_{nullptr, 0};    ///< m
};

// ---------------------------------------------------------------- binding

template <typename Scalar>
template <typename Storage>
void QpCore<Scalar>::bind(Storage& s, const QpSettings<Scalar>& settings, int n, int max_m) {
  settings_ = &settings;
  n_ = n;
  max_m_ = max_m;
  // A Map cannot be re-seated by assignment (that copies coefficients).
  auto point = [](auto& map, auto& plain) {
    using Map = std::remove_reference_t<decltype(map)>;
    new (&map) Map(plain.data(), plain.rows(), plain.cols());
  };
  point(hessian_, s.hessian);
  point(hinv_, s.hinv);
  point(hessian_by_block_, s.hessian_by_block);
  point(inverse_by_block_, s.inverse_by_block);
  point(order_, s.order);
  point(block_end_, s.block_end);
  point(position_, s.position);
  point(block_of_, s.block_of);
  point(next_twin_, s.next_twin);
  point(has_earlier_twin_, s.has_earlier_twin);
  point(f_, s.f);
  point(lb_, s.lb);
  point(ub_, s.ub);
  point(at_, s.at);
  point(la_, s.la);
  point(ua_, s.ua);
  point(row_norm_, s.row_norm);
  point(hinv_at_, s.hinv_at);
  point(have_direction_, s.have_direction);
  point(x_unc_, s.x_unc);
  point(gathered_, s.gathered);
  point(product_, s.product);
  point(x_, s.x);
  point(row_value_, s.row_value);
  point(row_unc_, s.row_unc);
  point(ws_constraint_, s.ws_constraint);
  point(ws_sign_, s.ws_sign);
  point(lambda_star_, s.lambda_star);
  point(lambda_, s.lambda);
  point(column_, s.column);
  point(direction_, s.direction);
  point(active_, s.active);
  point(warm_, s.warm);
  point(bound_mult_, s.bound_mult);
  point(row_mult_, s.row_mult);
  ldl_.bind(s.ldl_factor, s.ldl_pivots, s.ldl_work);
  // The row views are set by each solve; until then they view no rows.
  new (&rows_t_) ColumnsView(s.at.data(), n_, 0, Eigen::OuterStride<>(s.at.outerStride()));
  new (&directions_) ColumnsView(s.hinv_at.data(), n_, 0, Eigen::OuterStride<>(s.hinv_at.outerStride()));
}

template <typename Scalar>
void QpCore<Scalar>::assign(const QpCore& other) {
  m_ = other.m_;
  hessian_ready_ = other.hessian_ready_;
  warm_pending_ = other.warm_pending_;
  iteration_limit_ = other.iteration_limit_;
  updates_since_rebuild_ = other.updates_since_rebuild_;
  num_blocks_ = other.num_blocks_;
  info_ = other.info_;
  ldl_.assign(other.ldl_);
}

// ---------------------------------------------------------------- setup

template <typename Scalar>
template <typename DerivedH>
QpStatus QpCore<Scalar>::setHessian(
    const Eigen::MatrixBase<DerivedH>& hessian) {
  hessian_ready_ = false;
  if (hessian.rows() != n_ || hessian.cols() != n_ || !hessian.allFinite()) {
    return QpStatus::InvalidInput;
  }
  hessian_ = hessian;
  const Scalar scale = hessian_.cwiseAbs().maxCoeff();
  const Scalar asymmetry = (hessian_ - hessian_.transpose()).cwiseAbs().maxCoeff();
  if (asymmetry > std::sqrt(std::numeric_limits<Scalar>::epsilon()) * scale) {
    return QpStatus::InvalidInput;
  }
  if (!(scale > Scalar(0))) return QpStatus::NotPositiveDefinite;
  // The lower triangle is the matrix (the Cholesky reads only it); the upper
  // one becomes its mirror, so that products with H can read whole columns.
  for (int j = 1; j < n_; ++j) {
    for (int i = 0; i < j; ++i) hessian_(i, j) = hessian_(j, i);
  }
  MatrixMap& factor = hessian_by_block_;  // scratch until findBlocks()
  factor = hessian_;
  if (!detail::choleskyInPlace(factor)) return QpStatus::NotPositiveDefinite;
  detail::choleskyInverse(factor, hinv_, inverse_by_block_);
  // 1-norm condition number ‖H‖₁‖H⁻¹‖₁: beyond the limit, a Cholesky that
  // "succeeded" on a singular matrix would give answers with no valid digits.
  Scalar norm_h = Scalar(0);
  Scalar norm_hinv = Scalar(0);
  for (int j = 0; j < n_; ++j) {
    norm_h = std::max(norm_h, hessian_.col(j).template lpNorm<1>());
    norm_hinv = std::max(norm_hinv, hinv_.col(j).template lpNorm<1>());
  }
  if (!(norm_h * norm_hinv <= settings_->max_condition) || !hinv_.allFinite()) {
    return QpStatus::NotPositiveDefinite;
  }
  findBlocks();
  hessian_ready_ = true;
  return QpStatus::Optimal;
}

// Variables joined by a non-zero of H, directly or through a chain, form a
// block; H, and so H⁻¹, is block diagonal in that grouping (the Cholesky
// factor and its inverse keep the exact zeros between blocks). Found by a
// breadth-first search over the sparsity pattern, with order_ as the queue.
template <typename Scalar>
void QpCore<Scalar>::findBlocks() {
  IndexMap& block_of = block_of_;
  block_of.setConstant(-1);
  int filled = 0;
  num_blocks_ = 0;
  for (int seed = 0; seed < n_; ++seed) {
    if (block_of(seed) >= 0) continue;
    const int start = filled;
    block_of(seed) = num_blocks_;
    order_(filled++) = seed;
    for (int head = start; head < filled; ++head) {
      const int i = order_(head);
      for (int j = 0; j < n_; ++j) {
        if (block_of(j) < 0 && hessian_(i, j) != Scalar(0)) {
          block_of(j) = num_blocks_;
          order_(filled++) = j;
        }
      }
    }
    std::sort(order_.data() + start, order_.data() + filled);
    block_end_(num_blocks_++) = filled;
  }
  for (int p = 0; p < n_; ++p) {
    position_(order_(p)) = p;
    for (int r = 0; r < n_; ++r) {
      inverse_by_block_(r, p) = hinv_(order_(r), order_(p));
      hessian_by_block_(r, p) = hessian_(order_(r), order_(p));
    }
  }
  findTwins();
}

// Blocks with equal H entries (in their sorted order) have equal inverses:
// the MPC's x, y and z blocks when the weights are the same for every axis.
// Each block is compared with the first block of every earlier group of its
// size; singletons are left alone (nothing to share).
template <typename Scalar>
void QpCore<Scalar>::findTwins() {
  auto start_of = [&](int b) { return b == 0 ? 0 : block_end_(b - 1); };
  for (int b = 0; b < num_blocks_; ++b) {
    next_twin_(b) = -1;
    has_earlier_twin_(b) = 0;
  }
  for (int b = 1; b < num_blocks_; ++b) {
    const int size = block_end_(b) - start_of(b);
    if (size < 2) continue;
    for (int lead = 0; lead < b && !has_earlier_twin_(b); ++lead) {
      if (has_earlier_twin_(lead) || block_end_(lead) - start_of(lead) != size) continue;
      bool equal = true;
      for (int j = 0; j < size && equal; ++j) {
        for (int i = 0; i < size && equal; ++i) {
          equal = hessian_(order_(start_of(lead) + i), order_(start_of(lead) + j)) ==
                  hessian_(order_(start_of(b) + i), order_(start_of(b) + j));
        }
      }
      if (!equal) continue;
      int last = lead;
      while (next_twin_(last) >= 0) last = next_twin_(last);
      next_twin_(last) = b;
      has_earlier_twin_(b) = 1;
    }
  }
}

// out = Mv for M = H⁻¹ (whole: hinv_, by_block: inverse_by_block_) or M = H
// (hessian_, hessian_by_block_), block by block when H has more than one
// block; the blocks of a group of twins (findTwins), equal in H and so in
// H⁻¹, are multiplied together, three at a time.
// Trailing zeros of v (of each block's part of v) are skipped: an obstacle
// row at sample i touches only the inputs before i, the first i of each
// axis. `out` is taken as a const reference so that a column block can be
// passed (Eigen's idiom for writable expression arguments); it must not
// alias v.
template <typename Scalar>
template <typename DerivedV, typename DerivedOut>
void QpCore<Scalar>::multiplyByBlocks(const MatrixMap& whole, const MatrixMap& by_block,
                                      const Eigen::MatrixBase<DerivedV>& v,
                                      const Eigen::MatrixBase<DerivedOut>& out_) const {
  auto& out = const_cast<Eigen::MatrixBase<DerivedOut>&>(out_);
  // Length of the leading part of `values` that holds all its non-zeros.
  auto support = [](const auto& values, int length) {
    while (length > 0 && values(length - 1) == Scalar(0)) --length;
    return length;
  };
  if (num_blocks_ == 1) {
    const int used = support(v, n_);
    if (used == 0) {
      out.setZero();  // Eigen is not given empty products (see the tests' UBSan note)
    } else {
      out.noalias() = whole.leftCols(used) * v.head(used);
    }
    return;
  }
  for (int p = 0; p < n_; ++p) gathered_(p) = v(order_(p));
  for (int b = 0; b < num_blocks_; ++b) {
    if (has_earlier_twin_(b)) continue;  // done with the first of its group
    const int start = b == 0 ? 0 : block_end_(b - 1);
    const int size = block_end_(b) - start;
    if (size == 1) {
      product_(start) = by_block(start, start) * gathered_(start);
      continue;
    }
    const Eigen::Index stride = by_block.outerStride();
    const Scalar* shared = by_block.data() + start * stride + start;
    // The group's blocks, up to three at a time, against the first one's block.
    for (int member = b; member >= 0;) {
      const Scalar* rhs[3];
      Scalar* result[3];
      int count = 0;
      int used = 0;
      for (; member >= 0 && count < 3; member = next_twin_(member), ++count) {
        const int at = block_end_(member) - size;
        rhs[count] = gathered_.data() + at;
        result[count] = product_.data() + at;
        used = std::max(used, support(gathered_.segment(at, size), size));
      }
      if (count == 1) {
        const int at = static_cast<int>(rhs[0] - gathered_.data());
        if (used == 0) {
          product_.segment(at, size).setZero();
        } else {
          product_.segment(at, size).noalias() =
              by_block.block(start, start, size, used) * gathered_.segment(at, used);
        }
      } else if (count == 2) {
        detail::sharedBlockProduct<2>(shared, stride, size, used, rhs, result);
      } else {
        detail::sharedBlockProduct<3>(shared, stride, size, used, rhs, result);
      }
    }
  }
  for (int p = 0; p < n_; ++p) out(order_(p)) = product_(p);
}

// Points `columns` at `source` (n×m) in place when its columns are contiguous
// in memory, else copies it into `copy` and points there.
template <typename Scalar>
template <typename Derived>
void QpCore<Scalar>::view(const Eigen::MatrixBase<Derived>& source,
                                              MatrixMap& copy,
                                              ColumnsView& columns) {
  const Eigen::Index cols = source.cols();
  if constexpr ((Derived::Flags & Eigen::DirectAccessBit) != 0 &&
                (Derived::Flags & Eigen::RowMajorBit) == 0) {
    if (source.innerStride() == 1 && cols > 0) {
      new (&columns) ColumnsView(source.derived().data(), n_, cols,
                                 Eigen::OuterStride<>(source.outerStride()));
      return;
    }
  }
  if (cols > 0) copy.leftCols(cols) = source;
  new (&columns) ColumnsView(copy.data(), n_, cols, Eigen::OuterStride<>(copy.outerStride()));
}

// ---------------------------------------------------------------- solve

template <typename Scalar>
template <typename DerivedF, typename DerivedL, typename DerivedU>
QpStatus QpCore<Scalar>::solve(const Eigen::MatrixBase<DerivedF>& f,
                                                    const Eigen::MatrixBase<DerivedL>& lb,
                                                    const Eigen::MatrixBase<DerivedU>& ub) {
  // An empty block of the (already allocated) row storage stands for "no rows".
  return solve(f, lb, ub, at_.leftCols(0).transpose(), la_.head(0), ua_.head(0));
}

template <typename Scalar>
template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
          typename DerivedLA, typename DerivedUA>
QpStatus QpCore<Scalar>::solve(const Eigen::MatrixBase<DerivedF>& f,
                                                    const Eigen::MatrixBase<DerivedL>& lb,
                                                    const Eigen::MatrixBase<DerivedU>& ub,
                                                    const Eigen::MatrixBase<DerivedA>& A,
                                                    const Eigen::MatrixBase<DerivedLA>& lA,
                                                    const Eigen::MatrixBase<DerivedUA>& uA) {
  if (!loadProblem(f, lb, ub, A, lA, uA)) return fail(QpStatus::InvalidInput);
  return finish(run(false));
}

template <typename Scalar>
template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
          typename DerivedLA, typename DerivedUA, typename DerivedD>
QpStatus QpCore<Scalar>::solve(
    const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
    const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedA>& A,
    const Eigen::MatrixBase<DerivedLA>& lA, const Eigen::MatrixBase<DerivedUA>& uA,
    const Eigen::MatrixBase<DerivedD>& row_directions) {
  if (!loadProblem(f, lb, ub, A, lA, uA)) return fail(QpStatus::InvalidInput);
  if (m_ > 0) {
    if (row_directions.rows() != n_ || row_directions.cols() != m_) {
      return fail(QpStatus::InvalidInput);
    }
    view(row_directions, hinv_at_, directions_);
    if (!detail::allFinite(directions_)) return fail(QpStatus::InvalidInput);
  }
  return finish(run(true));
}

template <typename Scalar>
template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedA,
          typename DerivedLA, typename DerivedUA>
bool QpCore<Scalar>::loadProblem(const Eigen::MatrixBase<DerivedF>& f,
                                                      const Eigen::MatrixBase<DerivedL>& lb,
                                                      const Eigen::MatrixBase<DerivedU>& ub,
                                                      const Eigen::MatrixBase<DerivedA>& A,
                                                      const Eigen::MatrixBase<DerivedLA>& lA,
                                                      const Eigen::MatrixBase<DerivedUA>& uA) {
  info_ = QpInfo<Scalar>{};
  info_.warm_started = warm_pending_;
  iteration_limit_ = settings_->max_iterations > 0 ? settings_->max_iterations
                                                 : std::max(100, 5 * (n_ + max_m_));
  const Eigen::Index m = A.rows();
  if (!hessian_ready_) return false;
  if (f.size() != n_ || lb.size() != n_ || ub.size() != n_ || m > max_m_ ||
      (m > 0 && A.cols() != n_) || lA.size() != m || uA.size() != m) {
    m_ = 0;
    return false;
  }
  m_ = static_cast<int>(m);
  f_ = f;
  lb_ = lb;
  ub_ = ub;
  view(A.transpose(), at_, rows_t_);
  // Directions the solver forms itself (the other solve overload re-points this).
  new (&directions_)
      ColumnsView(hinv_at_.data(), n_, m_, Eigen::OuterStride<>(hinv_at_.outerStride()));
  la_.head(m_) = lA;
  ua_.head(m_) = uA;
  constexpr Scalar inf = std::numeric_limits<Scalar>::infinity();
  // NaN fails every comparison, so each test is written to reject it.
  for (int i = 0; i < n_; ++i) {
    if (!(lb_(i) <= ub_(i)) || !(lb_(i) < inf) || !(ub_(i) > -inf)) return false;
  }
  for (int k = 0; k < m_; ++k) {
    if (!(la_(k) <= ua_(k)) || !(la_(k) < inf) || !(ua_(k) > -inf)) return false;
  }
  if (!detail::allFinite(f_)) return false;
  // A NaN or Inf in a row makes its norm NaN or Inf; so does a row whose norm
  // overflows, which the violation scaling could not use either.
  if (m_ > 0) {
    row_norm_.head(m_) = rows_t_.colwise().norm().transpose();
    if (!detail::allFinite(row_norm_.head(m_))) return false;
  }
  return true;
}

template <typename Scalar>
QpStatus QpCore<Scalar>::fail(QpStatus status) {
  warm_pending_ = false;
  x_.setZero();
  bound_mult_.setZero();
  row_mult_.setZero();
  active_.setZero();
  info_.objective = Scalar(0);
  info_.primal_residual = Scalar(0);
  info_.dual_residual = Scalar(0);
  info_.status = status;
  return status;
}

template <typename Scalar>
bool QpCore<Scalar>::isEquality(int c) const {
  return c < n_ ? lb_(c) == ub_(c) : la_(c - n_) == ua_(c - n_);
}

template <typename Scalar>
Scalar QpCore<Scalar>::activeValue(int c, int sign) const {
  if (c < n_) return sign > 0 ? ub_(c) : lb_(c);
  return sign > 0 ? ua_(c - n_) : la_(c - n_);
}

template <typename Scalar>
void QpCore<Scalar>::ensureDirection(int c) {
  if (c < n_) return;  // a bound's H⁻¹e_i is a column of H⁻¹
  const int k = c - n_;
  if (have_direction_(k)) return;
  multiplyByBlocks(hinv_, inverse_by_block_, rows_t_.col(k), hinv_at_.col(k));
  have_direction_(k) = 1;
}

template <typename Scalar>
Scalar QpCore<Scalar>::gram(int c1, int c2) const {
  if (c1 < n_ && c2 < n_) return hinv_(c1, c2);
  if (c1 < n_) return directions_(c1, c2 - n_);
  if (c2 < n_) return directions_(c2, c1 - n_);
  return rows_t_.col(c1 - n_).dot(directions_.col(c2 - n_));
}

template <typename Scalar>
Scalar QpCore<Scalar>::normalValue(int c, const VectorMap& x) const {
  return c < n_ ? x(c) : rows_t_.col(c - n_).dot(x);
}

// Gram column of working-set position `position` against positions before it.
template <typename Scalar>
void QpCore<Scalar>::gramColumnAt(int position, VectorMap& column,
                                                       Scalar& diagonal) const {
  const int c = ws_constraint_(position);
  for (int i = 0; i < position; ++i) {
    column(i) = Scalar(ws_sign_(position) * ws_sign_(i)) * gram(ws_constraint_(i), c);
  }
  diagonal = gram(c, c);
}

template <typename Scalar>
void QpCore<Scalar>::gramColumn(int c, int sign, VectorMap& column,
                                                     Scalar& diagonal) const {
  // gram() spelt out per kind of c: this runs for every constraint that joins.
  const int q = ldl_.size();
  if (c < n_) {
    for (int i = 0; i < q; ++i) {
      const int w = ws_constraint_(i);
      const Scalar g = w < n_ ? hinv_(w, c) : directions_(c, w - n_);
      column(i) = Scalar(sign * ws_sign_(i)) * g;
    }
    diagonal = hinv_(c, c);
  } else {
    const int k = c - n_;
    for (int i = 0; i < q; ++i) {
      const int w = ws_constraint_(i);
      const Scalar g = w < n_ ? directions_(w, k) : rows_t_.col(w - n_).dot(directions_.col(k));
      column(i) = Scalar(sign * ws_sign_(i)) * g;
    }
    diagonal = rows_t_.col(k).dot(directions_.col(k));
  }
}

// Appends c with side `sign` to the working set if it is linearly independent
// of it; returns false (and changes nothing) when it is not.
template <typename Scalar>
bool QpCore<Scalar>::tryAdd(int c, int sign, Scalar multiplier) {
  const int q = ldl_.size();
  if (q >= n_) return false;  // n independent constraints already span everything
  ensureDirection(c);
  Scalar diagonal;
  gramColumn(c, sign, column_, diagonal);
  const Scalar pivot = ldl_.tryAppend(column_, diagonal);
  if (!(pivot > settings_->pivot_tolerance * diagonal) || !(diagonal > Scalar(0))) return false;
  ldl_.commit();
  ++updates_since_rebuild_;
  ws_constraint_(q) = c;
  ws_sign_(q) = static_cast<signed char>(sign);
  lambda_star_(q) = multiplier;
  active_(c) = static_cast<signed char>(sign);
  return true;
}

template <typename Scalar>
void QpCore<Scalar>::removeAt(int position) {
  const int q = ldl_.size();
  active_(ws_constraint_(position)) = 0;
  for (int i = position + 1; i < q; ++i) {
    ws_constraint_(i - 1) = ws_constraint_(i);
    ws_sign_(i - 1) = ws_sign_(i);
    lambda_star_(i - 1) = lambda_star_(i);
  }
  ldl_.remove(position);
  ++updates_since_rebuild_;
}

// x = x₀ − H⁻¹ Σ λ*_i s_i a_i: the primal point of the current multipliers.
// With blocks, a bound's column H⁻¹e_c is non-zero on its own block only: its
// part is summed in block order over that block alone, then scattered once.
template <typename Scalar>
void QpCore<Scalar>::primalFromMultipliers() {
  x_ = x_unc_;
  const int q = ldl_.size();
  const bool by_block = num_blocks_ > 1;
  if (by_block) product_.setZero();
  for (int i = 0; i < q; ++i) {
    const int c = ws_constraint_(i);
    const Scalar weight = lambda_star_(i) * Scalar(ws_sign_(i));
    if (c >= n_) {
      x_.noalias() -= weight * directions_.col(c - n_);
    } else if (by_block) {
      const int b = block_of_(c);
      const int start = b == 0 ? 0 : block_end_(b - 1);
      const int size = block_end_(b) - start;
      product_.segment(start, size).noalias() +=
          weight * inverse_by_block_.col(position_(c)).segment(start, size);
    } else {
      x_.noalias() -= weight * hinv_.col(c);
    }
  }
  if (by_block) {
    for (int p = 0; p < n_; ++p) x_(order_(p)) -= product_(p);
  }
}

// Finds the constraint outside the working set with the largest violation
// (rows scaled by ‖a‖ so that a row's scale does not decide). Also records A x.
// A violation counts only above primal_tolerance · (1 + max(|b|, ‖a‖‖x‖∞)):
// aᵀx carries rounding of order ε‖a‖‖x‖, and a dependent constraint that is
// violated by rounding alone would otherwise be reported as infeasibility.
template <typename Scalar>
bool QpCore<Scalar>::mostViolated(int& constraint, int& sign) {
  const Scalar tol = settings_->primal_tolerance;
  const Scalar x_scale = x_.cwiseAbs().maxCoeff();
  Scalar worst = Scalar(0);
  constraint = -1;
  auto consider = [&](int c, Scalar value, Scalar lower, Scalar upper, Scalar norm) {
    if (active_(c) != 0) return;
    const Scalar rounding = norm * x_scale;
    const Scalar below = lower - value;
    const Scalar above = value - upper;
    if (below > tol * (Scalar(1) + std::max(std::abs(lower), rounding)) && below > worst * norm) {
      worst = below / norm;
      constraint = c;
      sign = -1;
    } else if (above > tol * (Scalar(1) + std::max(std::abs(upper), rounding)) &&
               above > worst * norm) {
      worst = above / norm;
      constraint = c;
      sign = 1;
    }
  };
  // Bounds: a bound can be violated only where x is outside [lb, ub], which
  // one predictable test rules out for most variables. (An Eigen expression
  // for the whole test was no faster to run and much slower to compile.)
  for (int i = 0; i < n_; ++i) {
    if (!(x_(i) >= lb_(i) && x_(i) <= ub_(i))) consider(i, x_(i), lb_(i), ub_(i), Scalar(1));
  }
  if (m_ == 0) return constraint >= 0;
  row_value_.head(m_).noalias() = rows_t_.transpose() * x_;
  constexpr Scalar tiny = std::numeric_limits<Scalar>::min();
  for (int k = 0; k < m_; ++k) {
    consider(n_ + k, row_value_(k), la_(k), ua_(k), std::max(row_norm_(k), tiny));
  }
  return constraint >= 0;
}

// Rebuilds the LDLᵀ factor of the working set from fresh Gram entries.
template <typename Scalar>
void QpCore<Scalar>::refactor() {
  const int q = ldl_.size();
  ldl_.clear();
  for (int i = 0; i < q; ++i) {
    Scalar diagonal;
    gramColumnAt(i, column_, diagonal);
    ldl_.tryAppend(column_, diagonal);
    ldl_.commit();
  }
  updates_since_rebuild_ = 0;
}

// Rebuilds the factor unless nothing changed since the last rebuild (then a
// second rebuild would refuse the same candidate again). Rebuilding less often
// (say, once per q updates) is cheaper on degenerate soft QPs with a hundred
// active constraints, but then a stale factor wrongly calls a constraint
// dependent: Maros–Meszaros QPCSTAIR ends with a wrong-signed multiplier.
// Returns whether it rebuilt, so that the caller retries only then.
template <typename Scalar>
bool QpCore<Scalar>::refactorIfStale() {
  if (updates_since_rebuild_ == 0) return false;
  refactor();
  return true;
}

template <typename Scalar>
QpStatus QpCore<Scalar>::run(bool directions_given) {
  multiplyByBlocks(hinv_, inverse_by_block_, f_, x_unc_);
  x_unc_ = -x_unc_;
  if (m_ > 0) row_unc_.head(m_).noalias() = rows_t_.transpose() * x_unc_;
  ldl_.clear();
  updates_since_rebuild_ = 0;
  active_.setZero();
  have_direction_.head(m_).setConstant(directions_given ? 1 : 0);

  if (warm_pending_) {
    warm_pending_ = false;
    for (int c = 0; c < n_ + m_; ++c) {
      const int sign = warm_(c) > 0 ? 1 : (warm_(c) < 0 ? -1 : 0);
      // A side at ±infinity cannot be held: that part of the guess is void.
      if (sign != 0 && std::isfinite(activeValue(c, sign))) tryAdd(c, sign, Scalar(0));
    }
  }

  bool refreshed = false;  // the factor was rebuilt once against rounding
  for (;;) {
    const int q = ldl_.size();
    // 1. Multipliers that make every working constraint active:
    //    G λ = N_W x₀ − b_W, the stationary point of the restricted dual.
    for (int i = 0; i < q; ++i) {
      const int c = ws_constraint_(i);
      const int s = ws_sign_(i);
      const Scalar free_value = c < n_ ? x_unc_(c) : row_unc_(c - n_);
      lambda_(i) = Scalar(s) * (free_value - activeValue(c, s));
    }
    ldl_.solve(lambda_, lambda_);

    // 2. Dual feasibility. A negative inequality multiplier: step from λ*
    //    towards λ until the first one reaches zero, and drop it.
    int blocking = -1;
    Scalar step = Scalar(1);
    for (int i = 0; i < q; ++i) {
      if (isEquality(ws_constraint_(i)) || !(lambda_(i) < -settings_->dual_tolerance)) continue;
      const Scalar ratio =
          std::max(Scalar(0), lambda_star_(i) / (lambda_star_(i) - lambda_(i)));
      if (blocking < 0 || ratio < step) {
        step = ratio;
        blocking = i;
      }
    }
    if (blocking >= 0) {
      if (++info_.iterations > iteration_limit_) return QpStatus::IterationLimit;
      for (int i = 0; i < q; ++i) lambda_star_(i) += step * (lambda_(i) - lambda_star_(i));
      removeAt(blocking);
      continue;
    }

    // λ is dual feasible: take it. x is now the minimiser with W active.
    lambda_star_.head(q) = lambda_.head(q);
    primalFromMultipliers();

    // 3. Primal feasibility: none violated means every KKT condition holds.
    int c = -1;
    int sign = 0;
    if (!mostViolated(c, sign)) return QpStatus::Optimal;
    if (++info_.iterations > iteration_limit_) return QpStatus::IterationLimit;
    // A pivot that looks dependent may be rounding accumulated over many
    // updates of the factor: rebuild it once from the Gram entries and retry.
    if (tryAdd(c, sign, Scalar(0)) || (refactorIfStale() && tryAdd(c, sign, Scalar(0)))) continue;

    // 4. c depends on W: n_c = Σ p_i n_i. Raising λ_c by t while lowering λ_W
    //    by t·p keeps x and improves the dual by t times c's violation, so
    //    either a member of W reaches zero and leaves, or the dual is
    //    unbounded and the primal infeasible.
    for (int attempt = 0; attempt < n_; ++attempt) {
      const int qq = ldl_.size();
      ensureDirection(c);
      Scalar diagonal;
      gramColumn(c, sign, column_, diagonal);
      ldl_.solve(column_, direction_);
      int leaving = -1;
      Scalar t = Scalar(0);
      for (int i = 0; i < qq; ++i) {
        if (isEquality(ws_constraint_(i)) || !(direction_(i) > Scalar(0))) continue;
        const Scalar ratio = lambda_star_(i) / direction_(i);
        if (leaving < 0 || ratio < t) {
          t = ratio;
          leaving = i;
        }
      }
      if (leaving < 0) {
        // Before calling it infeasible, rule out rounding: at a degenerate
        // vertex a constraint through it can look violated by ~1e-8 after
        // many updates. Rebuild the factor and re-solve once; a violation
        // that persists but stays within √ε of scale is accepted as met.
        if (!refreshed) {
          refreshed = true;
          refactor();
          break;
        }
        const Scalar bound = activeValue(c, sign);
        const Scalar excess = Scalar(sign) * (normalValue(c, x_) - bound);
        const Scalar norm = c < n_ ? Scalar(1) : row_norm_(c - n_);
        const Scalar scale =
            Scalar(1) + std::max(std::abs(bound), norm * x_.cwiseAbs().maxCoeff());
        if (excess <= std::sqrt(std::numeric_limits<Scalar>::epsilon()) * scale) {
          return QpStatus::Optimal;
        }
        return QpStatus::Infeasible;
      }
      t = std::max(t, Scalar(0));
      for (int i = 0; i < qq; ++i) lambda_star_(i) -= t * direction_(i);
      removeAt(leaving);
      if (++info_.iterations > iteration_limit_) return QpStatus::IterationLimit;
      if (tryAdd(c, sign, t)) break;
    }
  }
}

template <typename Scalar>
QpStatus QpCore<Scalar>::finish(QpStatus status) {
  const int q = ldl_.size();
  if (status != QpStatus::Optimal) primalFromMultipliers();
  if (!detail::allFinite(x_)) return fail(QpStatus::NotPositiveDefinite);

  bound_mult_.setZero();
  row_mult_.head(m_).setZero();
  Scalar held = Scalar(0);  // Σ y_c · a_cᵀx over the working set
  for (int i = 0; i < q; ++i) {
    const int c = ws_constraint_(i);
    const Scalar y = lambda_star_(i) * Scalar(ws_sign_(i));
    if (status == QpStatus::Optimal && c < n_) x_(c) = activeValue(c, ws_sign_(i));
    if (isEquality(c)) active_(c) = static_cast<signed char>(QpSide::Upper);  // as documented
    if (c < n_) {
      bound_mult_(c) = y;
    } else {
      row_mult_(c - n_) = y;
    }
  }
  Scalar violation = Scalar(0);
  for (int i = 0; i < n_; ++i) {
    violation = std::max({violation, lb_(i) - x_(i), x_(i) - ub_(i)});
    held += bound_mult_(i) * x_(i);
  }
  if (m_ > 0) row_value_.head(m_).noalias() = rows_t_.transpose() * x_;
  for (int k = 0; k < m_; ++k) {
    violation = std::max({violation, la_(k) - row_value_(k), row_value_(k) - ua_(k)});
    held += row_mult_(k) * row_value_(k);
  }
  info_.primal_residual = violation;
  info_.active_constraints = q;
  if (settings_->compute_residuals) {
    // Reuse x_unc_ as scratch: it is not needed after the solve.
    multiplyByBlocks(hessian_, hessian_by_block_, x_, x_unc_);
    info_.objective = Scalar(0.5) * x_.dot(x_unc_) + f_.dot(x_);
    x_unc_ += f_ + bound_mult_;
    if (m_ > 0) x_unc_.noalias() += rows_t_ * row_mult_.head(m_);
    info_.dual_residual = x_unc_.cwiseAbs().maxCoeff();
  } else {
    // With Hx = −f − y_b − Aᵀy_r: ½xᵀHx + fᵀx = ½fᵀx − ½ Σ y_c a_cᵀx.
    info_.objective = Scalar(0.5) * (f_.dot(x_) - held);
  }
  // Overflow (data near the floating-point range) leaves no trustworthy
  // answer: report it as bad input rather than let inf or NaN out.
  if (!std::isfinite(info_.objective) || !std::isfinite(info_.primal_residual) ||
      !std::isfinite(info_.dual_residual)) {
    return fail(QpStatus::InvalidInput);
  }
  info_.status = status;
  return status;
}

}  // namespace mpc::detail
