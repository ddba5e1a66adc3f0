// The algorithm of mpc::QpSolver (see <mpc/qp/qp_solver.hpp> for the method
// and the contract), written once per scalar type. A QpCore is a short-lived
// view: each call of the solver forms one over its workspace and its state
// (qp_workspace.hpp), so every size of solver runs the same compiled code
// and the solver itself copies as plain data.
#pragma once

#include <mpc/qp/detail/gram_ldl.hpp>
#include <mpc/qp/detail/qp_workspace.hpp>
#include <mpc/qp/detail/shared_block_product.hpp>
#include <mpc/qp/detail/vector_kernels.hpp>
#include <mpc/qp/qp_types.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>

namespace mpc::detail {

/// How the general rows are read: row k of A, entry j, is at
/// data[k·row_stride + j·col_stride] (the caller's matrix, valid for one call).
template <typename Scalar>
struct RowsAccess {
  const Scalar* data = nullptr;
  Eigen::Index row_stride = 0;
  Eigen::Index col_stride = 1;
};

template <typename Scalar>
class QpCore {
 public:
  using VectorX = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using MatrixX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using VectorMap = Eigen::Map<VectorX>;
  using ConstVectorMap = Eigen::Map<const VectorX>;
  using MatrixMap = Eigen::Map<MatrixX>;

  QpCore(QpState<Scalar>& state, const QpSettings<Scalar>& settings, Scalar* scalars, int* indices,
         signed char* signs);
  static QpLayout layoutOf(const QpState<Scalar>& state) {
    return QpLayout(state.n, state.max_m, state.max_block);
  }

  template <typename DerivedH>
  QpSetupStatus setHessian(const Eigen::MatrixBase<DerivedH>& hessian);

  /// Solves with the problem data already copied into the workspace (f, lb,
  /// ub, lA, uA: loadVectors) and the rows read through `rows`;
  /// `directions` (column k = H⁻¹a_k, column stride `direction_stride`) or
  /// null.
  QpStatus solve(int m, RowsAccess<Scalar> rows, const Scalar* directions,
                 Eigen::Index direction_stride);
  /// Copies the vectors of a problem into the workspace; false on a size error.
  template <typename DerivedF, typename DerivedL, typename DerivedU, typename DerivedLA,
            typename DerivedUA>
  bool loadVectors(const Eigen::MatrixBase<DerivedF>& f, const Eigen::MatrixBase<DerivedL>& lb,
                   const Eigen::MatrixBase<DerivedU>& ub, const Eigen::MatrixBase<DerivedLA>& lA,
                   const Eigen::MatrixBase<DerivedUA>& uA);
  /// Refuses a solve before it starts (sizes, no Hessian): zero answer.
  QpStatus refuse(QpStatus status);

  /// out = H⁻¹v (length n each, no aliasing).
  void multiplyByInverse(const Scalar* v, Scalar* out);

 private:
  // ---- set-up
  template <typename Entry>
  void findBlocks(const Entry& h);
  template <typename Entry>
  void findTwins(const Entry& h);
  bool invertBlock(int b, Scalar& norm_h, Scalar& norm_hinv);
  int blockStart(int b) const { return b == 0 ? 0 : block_end_[b - 1]; }
  long packedColumn(int j) const {
    return static_cast<long>(j) * n_ - static_cast<long>(j) * (j - 1) / 2;
  }
  Scalar hessianEntry(int i, int j) const {  // block order, either triangle
    if (state_.hessian_in_blocks) {
      const int b = block_of_[order_[i]];
      if (b != block_of_[order_[j]]) return Scalar(0);
      const int start = blockStart(b);
      return hessian_[hessian_block_[b] + (i - start) +
                      static_cast<long>(j - start) * (block_end_[b] - start)];
    }
    return i >= j ? hessian_[packedColumn(j) + (i - j)] : hessian_[packedColumn(i) + (j - i)];
  }
  /// Column of H⁻¹ at block-order position r, over r's block: entry p of
  /// that block is column[p − blockStart].
  const Scalar* inverseColumn(int r) const {
    const int b = block_of_[order_[r]];
    const int start = blockStart(b);
    return hinv_ + inverse_block_[b] + static_cast<long>(r - start) * (block_end_[b] - start);
  }
  Scalar inverse(int p, int r) const {  // block-order positions, any two
    const int b = block_of_[order_[r]];
    return block_of_[order_[p]] == b ? inverseColumn(r)[p - blockStart(b)] : Scalar(0);
  }

  // ---- products
  void multiplyByBlocks(const Scalar* v, Scalar* out, bool inverse = true);
  template <typename First>
  void productOverBlocks(const Scalar* v, Scalar* out, bool inverse, Eigen::Index step,
                         First first);
  void multiplyByHessian(const Scalar* x, Scalar* hx);
  Scalar hessianMagnitude(int i, const Scalar* x) const;  // (|H||x|)_i
  Scalar rowDot(int k, const Scalar* v) const;
  Scalar rowMagnitude(int k, const Scalar* v) const;  // Σ_j |a_kj v_j|
  void rowAxpy(int k, Scalar weight, Scalar* out) const;
  void rowMagnitudeAxpy(int k, Scalar weight, Scalar* out) const;  // out += weight·|a_k|
  void rowsTimes(const Scalar* v, Scalar* out) const;
  bool parallel(int a, int b) const;  // normals of a and b parallel, either way, to √ε

  // ---- the active-set method
  bool isEquality(int c) const { return c < n_ ? lb_[c] == ub_[c] : la_[c - n_] == ua_[c - n_]; }
  Scalar activeValue(int c, int sign) const {
    if (c < n_) return sign > 0 ? ub_[c] : lb_[c];
    return sign > 0 ? ua_[c - n_] : la_[c - n_];
  }
  Scalar normalNorm(int c) const { return c < n_ ? Scalar(1) : row_norm_[c - n_]; }
  Scalar normalValue(int c, const Scalar* x) const { return c < n_ ? x[c] : rowDot(c - n_, x); }
  Scalar normalMagnitude(int c, const Scalar* x) const {
    return c < n_ ? std::abs(x[c]) : rowMagnitude(c - n_, x);
  }
  const Scalar* candidateDirection(int c);  // H⁻¹N_c in the variables' order
  void gramColumn(int c, int sign, int count, Scalar& diagonal);  // against positions < count
  bool tryAdd(int c, int sign, Scalar multiplier, bool relaxed = false);
  void removeAt(int position);
  QpStatus rebuild();  // the factor afresh; Optimal when done
  void primalFromMultipliers();
  bool mostViolated(int& constraint, int& sign);
  bool dependenceConfirmed(int c, int sign);
  bool provesInfeasible(int c, int sign);
  bool multipliersProveInfeasible();
  Scalar verify(bool may_refine);  // sets wrong_sign_ (−1: none)
  void refine();
  void setMultipliers();
  QpStatus iterate();
  QpStatus finish(QpStatus status);
  void endSwapRun() {  // any change but a dependent swap ends the run and its marks
    if (swapped_out_ == 0) return;
    for (int c = 0; c < n_ + m_; ++c) {
      if (aside_[c] < 0) aside_[c] = 0;
    }
    swapped_out_ = 0;
  }
  /// The working set as one number, whatever its order: a sum of each
  /// member's mixed (constraint, side); never 0 (empty: 1).
  std::uint64_t workingSetPrint() const {
    std::uint64_t print = 1;
    for (int i = 0; i < ldl_.size(); ++i) {
      std::uint64_t z = static_cast<std::uint64_t>(ws_constraint_[i]) * 2 + (ws_sign_[i] > 0);
      z = (z + 0x9e3779b97f4a7c15ULL) * 0xbf58476d1ce4e5b9ULL;  // splitmix64's mixing
      z = (z ^ (z >> 31)) * 0x94d049bb133111ebULL;
      print += z ^ (z >> 29);
    }
    return print == 0 ? 1 : print;
  }
  bool countIteration() {  // info_.iterations counts the changes made, never more
    if (info_.iterations >= iteration_limit_) return false;
    ++info_.iterations;
    return true;
  }
  void noteStep(Scalar length) {
    if (length > Scalar(0)) return;
    if (++degenerate_steps_ > n_ + m_) smallest_index_rule_ = true;
  }
  static Scalar ratio(Scalar measured, Scalar allowance) {
    if (measured != measured) return std::numeric_limits<Scalar>::max();  // NaN fails
    if (!(measured > Scalar(0))) return Scalar(0);
    const Scalar r = measured / allowance;
    return r < std::numeric_limits<Scalar>::max() ? r : std::numeric_limits<Scalar>::max();
  }

  QpState<Scalar>& state_;
  const QpSettings<Scalar>& settings_;
  QpInfo<Scalar>& info_;
  GramLdl<Scalar> ldl_;
  const int n_;
  const int max_m_;
  int m_;

  // Scalars (QpLayout): H⁻¹ and H in block order, then the vectors.
  Scalar* hinv_;
  Scalar* hessian_;
  Scalar *f_, *lb_, *ub_, *x_unc_, *x_, *bound_mult_, *gathered_, *product_;
  Scalar *lambda_star_, *lambda_, *column_, *direction_, *candidate_, *scratch_a_, *scratch_b_;
  Scalar* sign_size_;  ///< per variable: its stationarity entry's size when fine_signs_
  Scalar *la_, *ua_, *row_norm_, *row_value_, *row_unc_, *row_mult_;
  // Indices.
  int *order_, *block_end_, *position_, *block_of_, *next_twin_, *ws_constraint_, *group_;
  int* hessian_block_;  ///< per block: offset of its dense H block (hessian_in_blocks)
  int* inverse_block_;  ///< per block: offset of its dense H⁻¹ block
  int* row_end_;        ///< per row: one past its last non-zero (entries beyond are zero)
  // Signs.
  signed char *has_earlier_twin_, *ws_sign_, *active_, *warm_, *aside_, *have_direction_;
  Scalar* directions_cache_;  ///< H⁻¹a_k for k < cached_, valid where have_direction_
  int cached_ = 0;

  // Per solve.
  RowsAccess<Scalar> rows_;
  const Scalar* directions_ = nullptr;
  Eigen::Index direction_stride_ = 0;
  int candidate_of_ = -1;            ///< constraint whose H⁻¹N is in candidate_, −1: none
  bool row_values_current_ = false;  ///< row_value_ holds A x for the current x
  bool bounds_inside_ = false;       ///< x, as priced, is within every bound not held
  int iteration_limit_ = 0;
  int rebuild_limit_ = 0;
  int updates_since_rebuild_ = 0;
  int degenerate_steps_ = 0;
  bool smallest_index_rule_ = false;  ///< Bland's rule against cycling
  /// How many constraints are marked (aside_ = −1) as having left W in the
  /// current run of dependent swaps (no other change between them); 0: none.
  int swapped_out_ = 0;
  int unproven_ = -1;    ///< the last constraint whose dual ray was not proven
  int wrong_sign_ = -1;  ///< working-set position of the worst wrong-signed multiplier
  /// A verification found a wrong-signed multiplier: the iteration judges a
  /// bound's sign against its own entry's size (sign_size_) from then on.
  bool fine_signs_ = false;
  Scalar f_scale_ = Scalar(0);  ///< ‖f‖∞
};

// ---------------------------------------------------------------- views

template <typename Scalar>
QpCore<Scalar>::QpCore(QpState<Scalar>& state, const QpSettings<Scalar>& settings, Scalar* scalars,
                       int* indices, signed char* signs)
    : state_(state),
      settings_(settings),
      info_(state.info),
      ldl_(scalars + layoutOf(state).ldl, scalars + layoutOf(state).vector(kPivots),
           scalars + layoutOf(state).vector(kFactorWork), state.ldl_size, state.ldl_pending),
      n_(state.n),
      max_m_(state.max_m),
      m_(state.m) {
  const QpLayout at = layoutOf(state);
  hinv_ = scalars + at.hinv;
  hessian_ = scalars + at.hessian;
  f_ = scalars + at.vector(kF);
  lb_ = scalars + at.vector(kLowerBounds);
  ub_ = scalars + at.vector(kUpperBounds);
  x_unc_ = scalars + at.vector(kUnconstrained);
  x_ = scalars + at.vector(kX);
  bound_mult_ = scalars + at.vector(kBoundMultipliers);
  gathered_ = scalars + at.vector(kGathered);
  product_ = scalars + at.vector(kProduct);
  lambda_star_ = scalars + at.vector(kLambdaStar);
  lambda_ = scalars + at.vector(kLambda);
  column_ = scalars + at.vector(kColumn);
  direction_ = scalars + at.vector(kDirection);
  candidate_ = scalars + at.vector(kCandidate);
  scratch_a_ = scalars + at.vector(kScratchA);
  scratch_b_ = scalars + at.vector(kScratchB);
  sign_size_ = scalars + at.vector(kSignSizes);
  la_ = scalars + at.rowVector(kRowLower);
  ua_ = scalars + at.rowVector(kRowUpper);
  row_norm_ = scalars + at.rowVector(kRowNorm);
  row_value_ = scalars + at.rowVector(kRowValue);
  row_unc_ = scalars + at.rowVector(kRowUnconstrained);
  row_mult_ = scalars + at.rowVector(kRowMultipliers);
  order_ = indices + at.indexVector(kOrder);
  block_end_ = indices + at.indexVector(kBlockEnd);
  position_ = indices + at.indexVector(kPosition);
  block_of_ = indices + at.indexVector(kBlockOf);
  next_twin_ = indices + at.indexVector(kNextTwin);
  ws_constraint_ = indices + at.indexVector(kWorkingConstraint);
  group_ = indices + at.indexVector(kBlockGroup);
  hessian_block_ = indices + at.indexVector(kHessianBlock);
  inverse_block_ = indices + at.indexVector(kInverseBlock);
  row_end_ = indices + at.rowEnds();
  has_earlier_twin_ = signs + at.twinSigns();
  ws_sign_ = signs + at.workingSigns();
  active_ = signs + at.activeSigns();
  warm_ = signs + at.warmSigns();
  aside_ = signs + at.asideSigns();
  have_direction_ = signs + at.directionSigns();
  directions_cache_ = scalars + at.directions;
  cached_ = static_cast<int>(at.cached);
}

}  // namespace mpc::detail

#include <mpc/qp/detail/qp_core_iteration.hpp>
#include <mpc/qp/detail/qp_core_products.hpp>
#include <mpc/qp/detail/qp_core_setup.hpp>
#include <mpc/qp/detail/qp_core_verification.hpp>
#include <mpc/qp/detail/qp_core_working_set.hpp>
