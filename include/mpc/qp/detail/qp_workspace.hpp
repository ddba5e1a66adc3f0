// The memory of one QP solver: a contiguous workspace of scalars, indices and
// signs whose layout is a function of (n, m) alone, and the plain state that
// goes with it. The algorithm (qp_core.hpp) forms its views from these on
// every call, so a solver copies as plain data.
#pragma once

#include <mpc/qp/detail/gram_ldl.hpp>
#include <mpc/qp/qp_types.hpp>

#include <cstddef>
#include <cstring>
#include <memory>

namespace mpc::detail {

/// Element counts of the workspace of a solver with n variables, room for
/// m general rows and diagonal blocks of H of at most b variables (b = n: any
/// H). With s = sizeof(Scalar), the workspace takes
///
///   s · (2nb + n(n−1)/2 + 18n + 6m + kn)  +  4 · (9n + m)  +  (5n + 3m + k)  bytes
///
/// for b < n, and the same with 2nb replaced by n² + n(n+1)/2 for b = n;
/// k = min(m, 12) cached row directions:
///
/// H⁻¹, its distinct diagonal blocks dense (Σ size² ≤ nb, variables grouped by
/// block); H in the same order, the same way, or for b = n its packed lower
/// triangle when the dense blocks do not fit; the working set's Gram factor,
/// strictly lower part packed (at most n constraints are ever independent);
/// 18 vectors of n and 6 of m; H⁻¹a of the first k rows, formed when they
/// first enter in a solve; nine index vectors of n and one of m (where each
/// row's non-zeros end); five sign vectors (n or n + m each).
struct QpWorkspaceSize {
  long scalars;
  long indices;
  long signs;
  constexpr long bytes(long scalar_bytes) const {
    return scalars * scalar_bytes + indices * static_cast<long>(sizeof(int)) + signs;
  }
};

constexpr long packedSymmetricSize(long n) { return n * (n + 1) / 2; }

// clang-format off
/// The n-vectors of the scalar workspace, in order.
enum QpVector : long {
  kPivots, kFactorWork, kF, kLowerBounds, kUpperBounds, kUnconstrained, kX, kBoundMultipliers,
  kGathered, kProduct, kLambdaStar, kLambda, kColumn, kDirection, kCandidate, kScratchA,
  kScratchB, kSignSizes, kVectorCount
};
/// The m-vectors, in order.
enum QpRowVector : long {
  kRowLower, kRowUpper, kRowNorm, kRowValue, kRowUnconstrained, kRowMultipliers, kRowVectorCount
};
/// The index vectors (n each), in order.
enum QpIndexVector : long {
  kOrder, kBlockEnd, kPosition, kBlockOf, kNextTwin, kWorkingConstraint, kBlockGroup,
  kHessianBlock, kInverseBlock, kIndexVectorCount
  // clang-format on
};

/// Rows whose H⁻¹a a solve keeps once formed (the first ones of the
/// problem): enough for the planner's obstacle rows, small against n².
constexpr long kCachedDirections = 12;

/// Offsets into the workspace (in elements of each part).
struct QpLayout {
  long n, m;
  long block;   ///< b: the largest diagonal block of H it holds, 1 … n
  long cached;  ///< min(m, kCachedDirections)
  long hinv, hessian, ldl, vectors, row_vectors, directions, scalars;
  constexpr QpLayout(long num_vars, long max_rows, long max_block)
      : n(num_vars),
        m(max_rows),
        block(max_block <= 0 || max_block > num_vars ? num_vars : max_block),
        cached(max_rows < kCachedDirections ? max_rows : kCachedDirections),
        hinv(0),
        hessian(num_vars * block),
        ldl(hessian + hessianCapacity()),
        vectors(ldl + packedLowerSize(num_vars)),
        row_vectors(vectors + kVectorCount * num_vars),
        directions(row_vectors + kRowVectorCount * max_rows),
        scalars(directions + cached * num_vars) {}
  /// Scalars for H: its dense distinct blocks always fit for b < n; for
  /// b = n, the packed triangle does.
  constexpr long hessianCapacity() const { return block < n ? n * block : packedSymmetricSize(n); }
  constexpr long vector(QpVector k) const { return vectors + k * n; }
  constexpr long rowVector(QpRowVector k) const { return row_vectors + k * m; }
  constexpr long indexVector(QpIndexVector k) const { return k * n; }
  constexpr long rowEnds() const { return kIndexVectorCount * n; }
  // Signs: has-earlier-twin (n), working-set sides (n), then the active
  // set, the warm start and the set-aside flags (n + m each), then which
  // cached directions are formed (cached).
  constexpr long twinSigns() const { return 0; }
  constexpr long workingSigns() const { return n; }
  constexpr long activeSigns() const { return 2 * n; }
  constexpr long warmSigns() const { return 3 * n + m; }
  constexpr long asideSigns() const { return 4 * n + 2 * m; }
  constexpr long directionSigns() const { return 5 * n + 3 * m; }
  constexpr QpWorkspaceSize size() const {
    return {scalars, kIndexVectorCount * n + m, 5 * n + 3 * m + cached};
  }
};

/// Plain state of a solver between calls (no pointers: copies are copies).
template <typename Scalar>
struct QpState {
  int n = 0;
  int max_m = 0;
  int m = 0;              ///< rows of the last solve
  int max_block = 0;      ///< b of the layout (QpLayout::block)
  int largest_block = 0;  ///< of the last H given, which may exceed max_block
  int num_blocks = 1;     ///< diagonal blocks of H (variables grouped by block)
  int ldl_size = 0;       ///< q, the working set's size
  Scalar ldl_pending = Scalar(0);
  bool hessian_ready = false;
  bool hessian_in_blocks = false;  ///< H stored as dense distinct blocks, not packed
  /// s > 0 when the variables of every block of more than one are s apart
  /// (block b: v₀, v₀ + s, v₀ + 2s, …): its products then read and write
  /// the caller's vectors in place. 0: they are gathered.
  int block_step = 0;
  bool warm_pending = false;
  QpInfo<Scalar> info;
};

/// The workspace inside the solver object: no heap.
template <typename Scalar, long Scalars, long Indices, long Signs>
struct InlineWorkspace {
  Scalar scalar[Scalars > 0 ? Scalars : 1] = {};
  int index[Indices > 0 ? Indices : 1] = {};
  signed char sign[Signs > 0 ? Signs : 1] = {};
  explicit InlineWorkspace(QpWorkspaceSize) {}
};

/// The workspace on the heap, allocated once by the constructor; copies are
/// deep (and allocate).
template <typename Scalar>
class HeapWorkspace {
 public:
  Scalar* scalar;
  int* index;
  signed char* sign;

  explicit HeapWorkspace(QpWorkspaceSize size)
      : scalar(nullptr), index(nullptr), sign(nullptr), size_(size) {
    allocate();
  }
  HeapWorkspace(const HeapWorkspace& other)
      : scalar(nullptr), index(nullptr), sign(nullptr), size_(other.size_) {
    allocate();
    copyFrom(other);
  }
  HeapWorkspace& operator=(const HeapWorkspace& other) {
    if (this == &other) return *this;
    if (size_.scalars != other.size_.scalars || size_.indices != other.size_.indices ||
        size_.signs != other.size_.signs) {
      size_ = other.size_;
      allocate();
    }
    copyFrom(other);
    return *this;
  }
  ~HeapWorkspace() = default;

 private:
  void allocate() {
    scalars_.reset(new Scalar[static_cast<std::size_t>(size_.scalars)]());
    indices_.reset(new int[static_cast<std::size_t>(size_.indices)]());
    signs_.reset(new signed char[static_cast<std::size_t>(size_.signs)]());
    scalar = scalars_.get();
    index = indices_.get();
    sign = signs_.get();
  }
  void copyFrom(const HeapWorkspace& other) {
    std::memcpy(scalar, other.scalar, sizeof(Scalar) * static_cast<std::size_t>(size_.scalars));
    std::memcpy(index, other.index, sizeof(int) * static_cast<std::size_t>(size_.indices));
    std::memcpy(sign, other.sign, static_cast<std::size_t>(size_.signs));
  }
  QpWorkspaceSize size_;
  std::unique_ptr<Scalar[]> scalars_;
  std::unique_ptr<int[]> indices_;
  std::unique_ptr<signed char[]> signs_;
};

}  // namespace mpc::detail
