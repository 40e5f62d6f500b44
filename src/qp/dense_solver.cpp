#include "safeteleop/qp/dense_solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "dual_active_set.hpp"
#include "safeteleop/core/clock.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::qp {
namespace {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Idx = Eigen::Matrix<std::int64_t, Eigen::Dynamic, 1>;

// Rows: [0, m_eq) equalities, [m_eq, m_eq + m) general rows, [m_eq + m, m_eq + m + n) bounds.
//
// load() is the only read of the caller's matrices (DenseChanges::all / no_hessian): one read of
// [A_eq; A] gives each column's nonzero row range and every row's norm, whose sums of squares are also
// the finiteness test (the matrix itself is not copied: the caller passes it to every solve and
// promises, with `vectors`, that it did not change); at most one read of H gives finiteness, the
// diagonal test and the comparison with the previous H (kept: its diagonal, or a copy of a general H,
// whose Cholesky factor is only recomputed when it changed). The method's two kinds of access use two
// layouts: the values of all rows, A x, from the caller's column-major matrix, by chunks of 8 columns
// over their row ranges or, when the ranges cover most of the block, by one product; and the rows the
// method works with (a column of M, Σ cᵢaᵢ over the working set) row-major, gathered with their nonzero
// span [first, last] the first time they are used after a load. Condensed MPC rows are zero beyond
// their stage, so every product touches about half of the entries.
class DenseOracle final : public detail::RowOracle {
 public:
  DenseOracle(int n_cap, int rows_cap)
      : hbuf_(VecX::Zero(static_cast<Eigen::Index>(n_cap) * n_cap)),
        hdiag_(VecX::Zero(n_cap)),
        chol_(RowMat::Zero(n_cap, n_cap)),
        hinv_diag_(VecX::Zero(n_cap)),
        tmp_(VecX::Zero(n_cap)),
        a_(RowMat::Zero(std::max(rows_cap, 1), n_cap)),
        norms_(VecX::Ones(std::max(rows_cap, 1))),
        first_(Eigen::VectorXi::Zero(std::max(rows_cap, 1))),
        len_(Eigen::VectorXi::Zero(std::max(rows_cap, 1))),
        ready_(Eigen::Matrix<std::uint32_t, Eigen::Dynamic, 1>::Zero(std::max(rows_cap, 1))),
        cfirst_(Eigen::VectorXi::Zero(2 * n_cap)),
        clast_(Eigen::VectorXi::Zero(2 * n_cap)) {}

  int n() const noexcept { return n_; }
  int me() const noexcept { return me_; }
  int m() const noexcept { return m_; }
  bool loaded() const noexcept { return loaded_; }

  /// Validates and analyses H (unless `keep_hessian`) and [A_eq; A] (see the class comment).
  /// False (and nothing is taken from a later `vectors` solve) for non-finite entries or H not
  /// positive definite.
  bool load(const DenseProblem& p, bool keep_hessian) noexcept {
    const int n = static_cast<int>(p.H.rows());
    const bool comparable = loaded_ && n == n_;
    loaded_ = false;
    if (!(keep_hessian && comparable)) {
      hessian_same_ = comparable && factor_valid_;
      if (!load_hessian(p.H, n)) {
        factor_valid_ = false;
        return false;
      }
    } else {
      hessian_same_ = factor_valid_;
    }
    n_ = n;
    me_ = static_cast<int>(p.A_eq.rows());
    m_ = static_cast<int>(p.A.rows());
    rows_same_ = false;
    if (!analyse_rows(p.A_eq, 0, norms_.data()) || !analyse_rows(p.A, n_, norms_.data() + me_)) {
      factor_valid_ = false;
      return false;
    }
    if (++epoch_ == 0) {  // gathered rows are stale after a load
      ready_.setZero();
      epoch_ = 1;
    }
    if (!hessian_same_ && !factorise()) {
      factor_valid_ = false;
      return false;
    }
    factor_valid_ = true;
    loaded_ = true;
    return true;
  }

  /// DenseChanges::vectors: the matrices are those of the previous load; every row keeps its part of
  /// the factorisation under keep_working_set.
  void keep_matrices() noexcept {
    hessian_same_ = true;
    rows_same_ = true;
  }

  /// The caller's arrays of this solve (also after keep_matrices: the addresses may differ).
  void set_sources(const DenseProblem& p) noexcept {
    f_ = p.f.data();
    aeq_ = p.A_eq.data();
    ag_ = p.A.data();
  }

  void h_inv(double* v) const noexcept {
    if (diagonal_) {
      for (int i = 0; i < n_; ++i) v[i] *= hinv_diag_[i];
      return;
    }
    for (int i = 0; i < n_; ++i) {  // G z = v, G lower, row i contiguous
      const double* Gi = chol_.row(i).data();
      double s = v[i];
      for (int k = 0; k < i; ++k) s -= Gi[k] * v[k];
      v[i] = s / Gi[i];
    }
    for (int i = n_ - 1; i >= 0; --i) {  // Gᵀ x = z, column-oriented (row i of G)
      const double* Gi = chol_.row(i).data();
      const double xi = v[i] / Gi[i];
      v[i] = xi;
      for (int k = 0; k < i; ++k) v[k] -= Gi[k] * xi;
    }
  }

  void unconstrained(double* x_u) noexcept override {
    for (int i = 0; i < n_; ++i) x_u[i] = -f_[i];
    h_inv(x_u);
  }

  void values(const double* x, double* v) noexcept override {
    const int rows = me_ + m_;
    block_values(aeq_, me_, 0, x, v);
    block_values(ag_, m_, n_, x, v + me_);
    for (int i = 0; i < n_; ++i) v[rows + i] = x[i];
  }

  double row_norm(int r) noexcept override { return r < me_ + m_ ? norms_[r] : 1.0; }

  bool row_unchanged(int r) noexcept override { return hessian_same_ && (rows_same_ || r >= me_ + m_); }

  void m_column(int r, const int* W, int w, double* out, double* m_rr) noexcept override {
    const int nb0 = me_ + m_;
    if (diagonal_ && r >= nb0) {  // H⁻¹ e_k = e_k / h_k: O(1) per working row
      const int k = r - nb0;
      const double hk = hinv_diag_[k];
      for (int i = 0; i < w; ++i) {
        const int q = W[i];
        out[i] = q < nb0 ? entry(q, k) * hk : ((q - nb0 == k) ? hk : 0.0);
      }
      *m_rr = hk;
      return;
    }
    double* t = tmp_.data();
    if (diagonal_) {  // t = H⁻¹ a_r on the span of row r; entries of M by the intersection of spans
      const double* ar = row(r);
      const int f0 = first_[r], len = len_[r];
      double mrr = 0.0;
      for (int k = f0; k < f0 + len; ++k) {
        t[k] = ar[k] * hinv_diag_[k];
        mrr += ar[k] * t[k];
      }
      *m_rr = mrr;
      for (int i = 0; i < w; ++i) {
        const int q = W[i];
        if (q >= nb0) {
          const int k = q - nb0;
          out[i] = (k >= f0 && k < f0 + len) ? t[k] : 0.0;
          continue;
        }
        const double* aq = row(q);
        const int lo = std::max(f0, first_[q]);
        const int hi = std::min(f0 + len, first_[q] + len_[q]);
        out[i] = hi > lo
                     ? Eigen::Map<const VecX>(aq + lo, hi - lo).dot(Eigen::Map<const VecX>(t + lo, hi - lo))
                     : 0.0;
      }
      return;
    }
    if (r < nb0) {
      const double* ar = row(r);
      const int f0 = first_[r], f1 = first_[r] + len_[r];
      for (int i = 0; i < n_; ++i) t[i] = i >= f0 && i < f1 ? ar[i] : 0.0;
    } else {
      for (int i = 0; i < n_; ++i) t[i] = 0.0;
      t[r - nb0] = 1.0;
    }
    h_inv(t);
    *m_rr = row_dot(r, t);
    for (int i = 0; i < w; ++i) out[i] = row_dot(W[i], t);
  }

  void primal(const double* x_u, const int* W, const double* coef, int w, double* x) noexcept override {
    double* g = tmp_.data();
    adjoint(W, coef, w, g);
    h_inv(g);
    for (int i = 0; i < n_; ++i) x[i] = x_u[i] - g[i];
  }

  void adjoint(const int* W, const double* coef, int w, double* g) noexcept override {
    for (int i = 0; i < n_; ++i) g[i] = 0.0;
    const int nb0 = me_ + m_;
    for (int i = 0; i < w; ++i) {
      const int q = W[i];
      const double c = coef[i];
      if (q < nb0) {
        const double* aq = row(q);
        const int f0 = first_[q], len = len_[q];
        Eigen::Map<VecX>(g + f0, len) += c * Eigen::Map<const VecX>(aq + f0, len);
      } else {
        g[q - nb0] += c;
      }
    }
  }

  double gradient_scale() noexcept override { return h_scale_; }

  /// ½xᵀHx + fᵀx from the kept H (O(n) for a diagonal H).
  double objective(const double* x) const noexcept {
    double obj = 0.0;
    if (diagonal_) {
      for (int i = 0; i < n_; ++i) obj += x[i] * (0.5 * hdiag_[i] * x[i] + f_[i]);
      return obj;
    }
    const double* hc = hbuf_.data();
    for (int j = 0; j < n_; ++j) {
      const double hx = Eigen::Map<const VecX>(hc + static_cast<std::ptrdiff_t>(j) * n_, n_)
                            .dot(Eigen::Map<const VecX>(x, n_));
      obj += x[j] * (0.5 * hx + f_[j]);
    }
    return obj;
  }

 private:
  double entry(int r, int j) const noexcept {
    return r < me_ ? aeq_[r + static_cast<std::ptrdiff_t>(j) * me_]
                   : ag_[(r - me_) + static_cast<std::ptrdiff_t>(j) * m_];
  }

  /// Row r of [A_eq; A], row-major, with its nonzero span first_[r], len_[r]: gathered (O(n)) the first
  /// time the row is used after a load. Call before reading first_[r], len_[r].
  const double* row(int r) noexcept {
    double* dst = a_.row(r).data();
    if (ready_[r] != epoch_) {
      int f0 = n_, f1 = -1;
      for (int j = 0; j < n_; ++j) {
        const double v = entry(r, j);
        dst[j] = v;
        if (v != 0.0) {
          f0 = std::min(f0, j);
          f1 = j;
        }
      }
      first_[r] = f1 >= 0 ? f0 : 0;
      len_[r] = f1 >= 0 ? f1 - f0 + 1 : 0;
      ready_[r] = epoch_;
    }
    return dst;
  }

  double row_dot(int r, const double* w) noexcept {
    if (r >= me_ + m_) return w[r - me_ - m_];
    const double* ar = row(r);
    const int f0 = first_[r], len = len_[r];
    return Eigen::Map<const VecX>(ar + f0, len).dot(Eigen::Map<const VecX>(w + f0, len));
  }

  static constexpr int kChunk = 8;  // columns per chunk of block_values and analyse_rows

  // [lo, hi]: the union of the nonzero row ranges (cfirst_/clast_) of the columns c0 + j0 .. c0 + j0 + w − 1
  // of a block of rs rows; hi < lo when they are all zero.
  void chunk_rows(int c0, int j0, int w, int rs, int& lo, int& hi) const noexcept {
    lo = rs;
    hi = -1;
    for (int j = j0; j < j0 + w; ++j) {
      if (clast_[c0 + j] < cfirst_[c0 + j]) continue;
      lo = std::min(lo, cfirst_[c0 + j]);
      hi = std::max(hi, clast_[c0 + j]);
    }
  }

  // v = S x (S column-major, rs rows), in chunks of kChunk columns over the union of their nonzero row
  // ranges (cfirst_/clast_ at c0 + j): Eigen's gemv kernel on each chunk, so v is loaded and stored
  // once per chunk, not once per column, and the zero rows above / below a chunk are skipped. When the
  // chunks' ranges cover most of S (whole_, set by analyse_rows) one gemv over all of S is faster.
  void block_values(const double* S, int rs, int c0, const double* x, double* v) const noexcept {
    if (rs == 0) return;
    if (whole_[c0 == 0 ? 0 : 1]) {
      const Eigen::Map<const MatX> all(S, rs, n_);
      Eigen::Map<VecX>(v, rs).noalias() = all * Eigen::Map<const VecX>(x, n_);
      return;
    }
    for (int r = 0; r < rs; ++r) v[r] = 0.0;
    for (int j0 = 0; j0 < n_; j0 += kChunk) {
      const int w = std::min(kChunk, n_ - j0);
      int lo = 0, hi = 0;
      chunk_rows(c0, j0, w, rs, lo, hi);
      if (hi < lo) continue;
      const Eigen::Map<const MatX, 0, Eigen::OuterStride<>> block(
          S + static_cast<std::ptrdiff_t>(j0) * rs + lo, hi - lo + 1, w, Eigen::OuterStride<>(rs));
      Eigen::Map<VecX>(v + lo, hi - lo + 1).noalias() += block * Eigen::Map<const VecX>(x + j0, w);
    }
  }

  // One read of H at most. A general H bitwise equal to the kept copy (validated when it was kept) is the
  // same H: one memcmp. Otherwise the diagonal test first, as a bit test of the off-diagonal entries
  // (±0 only; a NaN or ±∞ is not zero), stopping at the first nonzero one; a diagonal H then needs only
  // its diagonal checked, a general one is copied with a branch-free finiteness test on the way.
  bool load_hessian(const MatX& H, int n) noexcept {
    const double* h = H.data();
    const std::size_t nn = static_cast<std::size_t>(n) * static_cast<std::size_t>(n);
    if (hessian_same_ && !diagonal_ && std::memcmp(h, hbuf_.data(), nn * sizeof(double)) == 0) {
      diagonal_next_ = false;  // hessian_same_ stays true; h_scale_ is that of this H
      return true;
    }
    bool diagonal = true;
    for (int j = 0; j < n && diagonal; ++j) {
      const double* col = h + static_cast<std::ptrdiff_t>(j) * n;
      diagonal = all_zero(col, j) && all_zero(col + j + 1, n - j - 1);
    }
    double scale = 0.0;
    bool same = hessian_same_ && diagonal == diagonal_;
    if (diagonal) {  // keep the diagonal: O(n)
      unsigned ok = 1;
      for (int i = 0; i < n; ++i) {
        const double d = h[static_cast<std::ptrdiff_t>(i) * (n + 1)];
        ok &= static_cast<unsigned>(d - d == 0.0);
        same = same && hdiag_[i] == d;
        hdiag_[i] = d;
        scale = std::max(scale, std::abs(d));
      }
      if (ok == 0) return false;
    } else {  // keep a copy (the Cholesky factor, O(n³), is recomputed: this H differs from the kept one)
      double* dst = hbuf_.data();
      unsigned ok = 1;  // h − h == 0 fails for ±∞ and NaN
      for (std::size_t k = 0; k < nn; ++k) {
        dst[k] = h[k];
        ok &= static_cast<unsigned>(h[k] - h[k] == 0.0);
      }
      if (ok == 0) return false;
      for (int i = 0; i < n; ++i)
        scale = std::max(scale, std::abs(h[static_cast<std::ptrdiff_t>(i) * (n + 1)]));
      same = false;
    }
    hessian_same_ = same;
    diagonal_next_ = diagonal;
    h_scale_ = scale;
    return true;
  }

  bool factorise() noexcept {
    diagonal_ = diagonal_next_;
    if (diagonal_) {
      for (int i = 0; i < n_; ++i) {
        if (!(hdiag_[i] > 0.0)) return false;
        hinv_diag_[i] = 1.0 / hdiag_[i];
      }
      return true;
    }
    // Cholesky H = G Gᵀ (lower G, row-major: the inner products run along rows); symmetric part of H.
    const Eigen::Map<const MatX> hc(hbuf_.data(), n_, n_);
    for (int j = 0; j < n_; ++j) {
      double* Gj = chol_.row(j).data();
      double d = hc(j, j);
      for (int k = 0; k < j; ++k) d -= Gj[k] * Gj[k];
      if (!(d > 1e-300)) return false;
      const double g = std::sqrt(d);
      Gj[j] = g;
      for (int i = j + 1; i < n_; ++i) {
        double* Gi = chol_.row(i).data();
        double s = 0.5 * (hc(i, j) + hc(j, i));
        for (int k = 0; k < j; ++k) s -= Gi[k] * Gj[k];
        Gi[j] = s / g;
      }
    }
    return true;
  }

  // One read of S: per column, the range of its nonzero rows (block-local; contiguous scans from both
  // ends that test 8 entries at a time for ±0, so the zeros at the column ends, most of a condensed MPC
  // column above its stage, cost about one OR each), then over each chunk of kChunk columns' ranges the
  // row norms into nsq (the squares summed negated, then square roots). A ±∞ or NaN
  // entry lies inside its column's range and makes its row's sum non-finite, so the sums are also the
  // finiteness test; only when one is not finite is S tested entry by entry (a finite row whose squares
  // overflow gets its norm by Eigen's stableNorm).
  bool analyse_rows(const MatX& S, int c0, double* nsq) noexcept {
    const int rs = static_cast<int>(S.rows());
    if (rs == 0) return true;
    for (int j = 0; j < n_; ++j) {
      const double* col = S.data() + static_cast<std::ptrdiff_t>(j) * rs;
      int lo = 0;
      while (lo + 8 <= rs && all_zero8(col + lo)) lo += 8;
      while (lo < rs && col[lo] == 0.0) ++lo;
      int hi = rs - 1;
      if (lo < rs) {
        while (hi - 7 > lo && all_zero8(col + hi - 7)) hi -= 8;
        while (col[hi] == 0.0) --hi;
      }
      cfirst_[c0 + j] = lo;
      clast_[c0 + j] = lo < rs ? hi : -1;
    }
    for (int r = 0; r < rs; ++r) nsq[r] = 0.0;
    std::int64_t covered = 0;  // entries inside the chunks' row ranges
    for (int j0 = 0; j0 < n_; j0 += kChunk) {
      const int w = std::min(kChunk, n_ - j0);
      int lo = 0, hi = 0;
      chunk_rows(c0, j0, w, rs, lo, hi);
      if (hi < lo) continue;
      covered += static_cast<std::int64_t>(hi - lo + 1) * w;
      const double* col = S.data() + static_cast<std::ptrdiff_t>(j0) * rs;
      if (w == kChunk) {
        const std::ptrdiff_t st = rs;
        const double* __restrict a = col;
        double* __restrict q = nsq;
        for (int r = lo; r <= hi; ++r) {
          const double s0 = a[r] * a[r] + a[r + st] * a[r + st];
          const double s1 = a[r + 2 * st] * a[r + 2 * st] + a[r + 3 * st] * a[r + 3 * st];
          const double s2 = a[r + 4 * st] * a[r + 4 * st] + a[r + 5 * st] * a[r + 5 * st];
          const double s3 = a[r + 6 * st] * a[r + 6 * st] + a[r + 7 * st] * a[r + 7 * st];
          q[r] -= (s0 + s1) + (s2 + s3);
        }
      } else {
        for (int j = 0; j < w; ++j) {
          const double* a = col + static_cast<std::ptrdiff_t>(j) * rs;
          for (int r = lo; r <= hi; ++r) nsq[r] -= a[r] * a[r];
        }
      }
    }
    // Chunked products cost about 4/3 of one gemv per entry (measured on dense random rows).
    whole_[c0 == 0 ? 0 : 1] = 4 * covered > 3 * static_cast<std::int64_t>(rs) * n_;
    unsigned ok = 1;  // every sum finite
    for (int r = 0; r < rs; ++r) ok &= static_cast<unsigned>(nsq[r] - nsq[r] == 0.0);
    if (ok != 0) {
      Eigen::Map<VecX> norms(nsq, rs);
      norms = (-norms).cwiseSqrt();  // vectorised
      return true;
    }
    for (int j = 0; j < n_; ++j) {  // outside the ranges every entry is ±0
      const double* col = S.data() + static_cast<std::ptrdiff_t>(j) * rs;
      for (int r = cfirst_[c0 + j]; r <= clast_[c0 + j]; ++r)
        if (!std::isfinite(col[r])) return false;
    }
    for (int r = 0; r < rs; ++r) nsq[r] = std::isfinite(nsq[r]) ? std::sqrt(-nsq[r]) : S.row(r).stableNorm();
    return true;
  }

  static std::uint64_t bits(const double* p) noexcept {
    std::uint64_t b;
    std::memcpy(&b, p, sizeof b);
    return b;
  }

  static bool all_zero8(const double* p) noexcept {  // all of p[0..7] are ±0 (the shift drops the sign)
#if defined(__SSE2__)
    const auto* q = reinterpret_cast<const __m128i*>(p);
    const __m128i o = _mm_or_si128(_mm_or_si128(_mm_loadu_si128(q), _mm_loadu_si128(q + 1)),
                                   _mm_or_si128(_mm_loadu_si128(q + 2), _mm_loadu_si128(q + 3)));
    return _mm_movemask_epi8(_mm_cmpeq_epi32(_mm_slli_epi64(o, 1), _mm_setzero_si128())) == 0xffff;
#else
    return (((bits(p) | bits(p + 1)) | (bits(p + 2) | bits(p + 3))) |
            ((bits(p + 4) | bits(p + 5)) | (bits(p + 6) | bits(p + 7))))
               << 1 ==
           0;
#endif
  }

  static bool all_zero(const double* p, int len) noexcept {  // all of p[0..len) are ±0
    int k = 0;
    for (; k + 8 <= len; k += 8)
      if (!all_zero8(p + k)) return false;
    std::uint64_t b = 0;
    for (; k < len; ++k) b |= bits(p + k);
    return b << 1 == 0;
  }

  VecX hbuf_;    // copy of a general H, n × n column-major (stride n)
  VecX hdiag_;   // diagonal of H
  RowMat chol_;  // lower Cholesky factor of a general H
  VecX hinv_diag_, tmp_;
  RowMat a_;                     // rows of [A_eq; A] gathered row-major (valid where ready_ == epoch_)
  VecX norms_;                   // ‖a_r‖ of [A_eq; A]
  Eigen::VectorXi first_, len_;  // nonzero span of each row
  Eigen::Matrix<std::uint32_t, Eigen::Dynamic, 1> ready_;
  Eigen::VectorXi cfirst_, clast_;  // nonzero row range of each column (A_eq block, then A), block-local
  bool whole_[2] = {true, true};    // A_eq, A: values by one gemv over the block (not by chunks)
  const double* f_ = nullptr;
  const double* aeq_ = nullptr;
  const double* ag_ = nullptr;
  std::uint32_t epoch_ = 1;
  int n_ = 0, me_ = 0, m_ = 0;
  double h_scale_ = 0.0;
  bool diagonal_ = true, diagonal_next_ = true;
  bool hessian_same_ = false;  // H (and its factor) equal to the previous solve's
  bool rows_same_ = false;     // A_eq, A equal to the previous solve's (DenseChanges::vectors)
  bool factor_valid_ = false;  // hinv_diag_ / chol_ factorise the kept H
  bool loaded_ = false;        // the last load completed (a later `vectors` solve may rely on it)
};

template <typename Derived>
bool finite(const Eigen::DenseBase<Derived>& m) noexcept {
  unsigned ok = 1;  // v − v == 0 fails for ±∞ and NaN; no early exit, no dependency chain
  const auto* d = m.derived().data();
  for (Eigen::Index i = 0; i < m.size(); ++i) ok &= static_cast<unsigned>(d[i] - d[i] == 0.0);
  return ok != 0;
}

double clamp_bound(double v) noexcept {
  if (v >= kInfinity) return kInfinity;
  if (v <= -kInfinity) return -kInfinity;
  return v;
}

}  // namespace

struct DenseSolver::Impl {
  Impl(int n, int me, int m, const Settings& s)
      : n_cap(n),
        me_cap(me),
        m_cap(m),
        settings(s),
        core(n, me + m + n),
        oracle(n, me + m),
        x(VecX::Zero(n)),
        y_eq(VecX::Zero(me)),
        y(VecX::Zero(m)),
        y_b(VecX::Zero(n)),
        f_eq(VecX::Zero(me)),
        f_y(VecX::Zero(m)),
        f_b(VecX::Zero(n)) {}
  int n_cap, me_cap, m_cap;
  Settings settings;
  detail::DualActiveSet core;
  DenseOracle oracle;
  VecX x, y_eq, y, y_b, f_eq, f_y, f_b;
  int n = 0, me = 0, m = 0;
  Info info;

  Status fail(Status s, std::int64_t t0) noexcept {
    info = Info{};
    info.status = s;
    info.solve_us = 1e-3 * static_cast<double>(monotonic_ns() - t0);
    return s;
  }

  Status solve(const DenseProblem& p, WarmStart warm, DenseChanges changes) noexcept {
    const std::int64_t t0 = monotonic_ns();
    const auto nn = p.H.rows();
    const auto pm = p.A.rows();
    const auto pme = p.A_eq.rows();
    const bool has_bounds = p.lb.size() > 0 || p.ub.size() > 0;
    if (nn <= 0 || nn > n_cap || p.H.cols() != nn || p.f.size() != nn || pm > m_cap || pme > me_cap ||
        (pm > 0 && p.A.cols() != nn) || p.l.size() != pm || p.u.size() != pm ||
        (pme > 0 && p.A_eq.cols() != nn) || p.b_eq.size() != pme ||
        (has_bounds && (p.lb.size() != nn || p.ub.size() != nn)))
      return fail(Status::invalid_input, t0);
    if (!finite(p.f) || !finite(p.b_eq)) return fail(Status::invalid_input, t0);
    const int n_new = static_cast<int>(nn);
    const int m_new = static_cast<int>(pm);
    const int me_new = static_cast<int>(pme);
    // The vectors: O(n + m) per solve.
    double* lo = core.lo();
    double* up = core.up();
    for (int i = 0; i < me_new; ++i) lo[i] = up[i] = p.b_eq[i];
    for (int i = 0; i < m_new; ++i) {
      if (std::isnan(p.l[i]) || std::isnan(p.u[i]) || p.l[i] > p.u[i]) return fail(Status::invalid_input, t0);
      lo[me_new + i] = clamp_bound(p.l[i]);
      up[me_new + i] = clamp_bound(p.u[i]);
    }
    for (int i = 0; i < n_new; ++i) {
      const double l = has_bounds ? p.lb[i] : -kInfinity;
      const double u = has_bounds ? p.ub[i] : kInfinity;
      if (std::isnan(l) || std::isnan(u) || l > u) return fail(Status::invalid_input, t0);
      lo[me_new + m_new + i] = clamp_bound(l);
      up[me_new + m_new + i] = clamp_bound(u);
    }
    // The matrices: one pass over what may have changed, nothing when the caller says nothing did.
    bool reuse = changes == DenseChanges::vectors || warm == WarmStart::keep;
    if (reuse && !(oracle.loaded() && oracle.n() == n_new && oracle.me() == me_new && oracle.m() == m_new))
      reuse = false;
    if (reuse)
      oracle.keep_matrices();
    else if (!oracle.load(p, changes == DenseChanges::no_hessian))
      return fail(Status::invalid_input, t0);
    oracle.set_sources(p);
    n = n_new;
    m = m_new;
    me = me_new;
    const int rows = me + m + n;
    core.set_sizes(n, rows);

    const Status s = core.run(oracle, settings, warm);
    const double* xs = core.x();
    const double* ys = core.y();
    const double* ray = core.farkas();
    for (int i = 0; i < n; ++i) x[i] = xs[i];
    for (int i = 0; i < me; ++i) {
      y_eq[i] = ys[i];
      f_eq[i] = ray[i];
    }
    for (int i = 0; i < m; ++i) {
      y[i] = ys[me + i];
      f_y[i] = ray[me + i];
    }
    for (int i = 0; i < n; ++i) {
      y_b[i] = ys[me + m + i];
      f_b[i] = ray[me + m + i];
    }
    info.status = s;
    info.iterations = core.iterations();
    info.active_constraints = core.working_set_size();
    if (s == Status::solved) {
      // Stationarity Hx = −f − Σ y_r a_r gives ½xᵀHx + fᵀx = ½(fᵀx − Σ y_r a_rᵀx), with a_rᵀx the row
      // values the method already holds: O(n + rows) instead of O(n²).
      const double* v = core.values();
      double fx = 0.0, yv = 0.0;
      for (int i = 0; i < n; ++i) fx += p.f[i] * xs[i];
      for (int r = 0; r < rows; ++r) yv += ys[r] * v[r];
      info.objective = 0.5 * (fx - yv);
    } else {
      info.objective = oracle.objective(xs);
    }
    info.solve_us = 1e-3 * static_cast<double>(monotonic_ns() - t0);
    return s;
  }
};

DenseSolver::DenseSolver(int n_capacity, int m_eq_capacity, int m_capacity, const Settings& settings) {
  require(n_capacity > 0, "n_capacity", "must be positive", n_capacity);
  require(m_eq_capacity >= 0, "m_eq_capacity", "must be >= 0", m_eq_capacity);
  require(m_capacity >= 0, "m_capacity", "must be >= 0", m_capacity);
  settings.validate();
  impl_ = std::make_unique<Impl>(n_capacity, m_eq_capacity, m_capacity, settings);
}
DenseSolver::~DenseSolver() = default;
DenseSolver::DenseSolver(DenseSolver&&) noexcept = default;
DenseSolver& DenseSolver::operator=(DenseSolver&&) noexcept = default;

Status DenseSolver::solve(const DenseProblem& problem, WarmStart warm_start, DenseChanges changes) noexcept {
  return impl_->solve(problem, warm_start, changes);
}
Eigen::Ref<const VecX> DenseSolver::x() const noexcept { return impl_->x.head(impl_->n); }
Eigen::Ref<const VecX> DenseSolver::y_eq() const noexcept { return impl_->y_eq.head(impl_->me); }
Eigen::Ref<const VecX> DenseSolver::y() const noexcept { return impl_->y.head(impl_->m); }
Eigen::Ref<const VecX> DenseSolver::y_bounds() const noexcept { return impl_->y_b.head(impl_->n); }
Eigen::Ref<const VecX> DenseSolver::farkas_y_eq() const noexcept { return impl_->f_eq.head(impl_->me); }
Eigen::Ref<const VecX> DenseSolver::farkas_y() const noexcept { return impl_->f_y.head(impl_->m); }
Eigen::Ref<const VecX> DenseSolver::farkas_y_bounds() const noexcept { return impl_->f_b.head(impl_->n); }
const Info& DenseSolver::info() const noexcept { return impl_->info; }
const Settings& DenseSolver::settings() const noexcept { return impl_->settings; }
void DenseSolver::set_settings(const Settings& settings) {
  settings.validate();
  impl_->settings = settings;
}

}  // namespace safeteleop::qp
