#include "parallax/core/gemm.hpp"

#include "parallax/core/random.hpp"
#include "parallax/core/thread_pool.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <vector>

using namespace parallax;

namespace {

// Sizes around every micro-tile edge (6 rows; 8, 16, 32 or 64 columns; 1 to 16 lanes).
const std::size_t sizes[] = {1, 7, 15, 17, 33, 100};
const std::size_t depths[] = {1, 7, 17, 100};
constexpr Trans transposes[][2] = {{Trans::no, Trans::no}, {Trans::no, Trans::yes}, {Trans::yes, Trans::no}, {Trans::yes, Trans::yes}};

template <class T>
std::vector<T> random_vector(std::size_t n, std::uint64_t seed)
{
    Rng rng(seed);
    std::vector<T> v(n);
    for (auto& x : v) x = T(rng.uniform_double(-1, 1));
    return v;
}

// One product with padded leading dimensions. C's padding columns hold a sentinel that must survive,
// and with beta == 0 its live entries start as NaN, which must never be read.
template <class T>
struct Problem {
    Trans ta, tb;
    std::size_t m, n, k, lda, ldb, ldc;
    T alpha, beta;
    std::vector<T> a, b, c0;

    Problem(Trans ta_, Trans tb_, std::size_t m_, std::size_t n_, std::size_t k_, T alpha_, T beta_, std::size_t pad, std::uint64_t seed)
        : ta(ta_), tb(tb_), m(m_), n(n_), k(k_), alpha(alpha_), beta(beta_)
    {
        lda = (ta == Trans::no ? k : m) + pad;
        ldb = (tb == Trans::no ? n : k) + pad;
        ldc = n + pad;
        a = random_vector<T>((ta == Trans::no ? m : k) * lda, seed);
        b = random_vector<T>((tb == Trans::no ? k : n) * ldb, seed + 1);
        c0 = random_vector<T>(m * ldc, seed + 2);
        for (std::size_t i = 0; i < m; ++i)
            for (std::size_t j = 0; j < ldc; ++j)
                if (j >= n) c0[i * ldc + j] = T(1234.5);
                else if (beta == T(0)) c0[i * ldc + j] = std::numeric_limits<T>::quiet_NaN();
    }

    std::vector<T> run(ThreadPool* pool) const
    {
        std::vector<T> c = c0;
        gemm(ta, tb, m, n, k, alpha, a.data(), lda, b.data(), ldb, beta, c.data(), ldc, pool);
        return c;
    }

    // Reference result, and the same product on |A|, |B|, |C|: the scale of each entry's rounding error.
    void check(const std::vector<T>& got) const
    {
        std::vector<T> want = c0, scale = c0;
        gemm_reference(ta, tb, m, n, k, alpha, a.data(), lda, b.data(), ldb, beta, want.data(), ldc);
        std::vector<T> abs_a(a), abs_b(b);
        for (auto& x : abs_a) x = std::abs(x);
        for (auto& x : abs_b) x = std::abs(x);
        for (auto& x : scale) x = std::abs(x);
        gemm_reference(ta, tb, m, n, k, std::abs(alpha), abs_a.data(), lda, abs_b.data(), ldb, std::abs(beta), scale.data(), ldc);
        const double eps = std::numeric_limits<T>::epsilon();
        std::size_t bad = 0;
        for (std::size_t i = 0; i < m; ++i)
            for (std::size_t j = 0; j < ldc; ++j) {
                const std::size_t p = i * ldc + j;
                const bool ok = j >= n ? got[p] == T(1234.5)
                                       : std::abs(double(got[p]) - double(want[p])) <= 2.0 * double(k + 2) * eps * double(scale[p]) + 1e-300;
                if (!ok && bad++ < 5) {
                    INFO("i = " << i << " j = " << j << " got " << got[p] << " want " << want[p]);
                    CHECK(ok);
                }
            }
        CHECK(bad == 0);
    }
};

bool same_bits(const std::vector<float>& x, const std::vector<float>& y) { return x == y; }
bool same_bits(const std::vector<double>& x, const std::vector<double>& y) { return x == y; }

}  // namespace

TEST_CASE_TEMPLATE("gemm: every transpose, edge sizes, alpha/beta and padded leading dimensions match the reference", T, float, double)
{
    const T scalars[][2] = {{T(1), T(0)}, {T(1), T(1)}, {T(-0.5), T(0.75)}, {T(2), T(0)}};
    std::uint64_t seed = 1;
    for (const auto& tr : transposes)
        for (std::size_t m : sizes)
            for (std::size_t n : sizes)
                for (std::size_t k : depths) {
                    const auto& s = scalars[seed % 4];
                    const Problem<T> p(tr[0], tr[1], m, n, k, s[0], s[1], seed % 3 == 0 ? 0 : 3, seed);
                    CAPTURE(int(tr[0]));
                    CAPTURE(int(tr[1]));
                    CAPTURE(m);
                    CAPTURE(n);
                    CAPTURE(k);
                    CAPTURE(s[1]);
                    p.check(p.run(nullptr));
                    seed += 3;
                }
}

TEST_CASE_TEMPLATE("gemm: products that cross the K, N and thread blocks, with and without a 2-thread pool", T, float, double)
{
    ThreadPool pool(2);
    struct Shape {
        std::size_t m, n, k;
    };
    // K past one K block (384 floats, 192 doubles), N past one B block (336 to 320 columns), and products
    // big enough to fan out, split along M (M >= N) and along N.
    const Shape shapes[] = {{13, 530, 300}, {257, 33, 257}, {150, 130, 60}, {40, 700, 50}, {9, 1000, 600}, {1, 2000, 600}};
    std::uint64_t seed = 100;
    for (const auto& tr : transposes)
        for (const auto& sh : shapes) {
            const Problem<T> p(tr[0], tr[1], sh.m, sh.n, sh.k, T(1), seed % 2 ? T(1) : T(0), 5, seed);
            CAPTURE(int(tr[0]));
            CAPTURE(int(tr[1]));
            CAPTURE(sh.m);
            CAPTURE(sh.n);
            CAPTURE(sh.k);
            const auto serial = p.run(nullptr), threaded = p.run(&pool);
            p.check(serial);
            p.check(threaded);
            // Repeats give the same bits; the fast path never splits K, so the thread count does not matter either.
            CHECK(same_bits(threaded, p.run(&pool)));
            if constexpr (gemm_has_fast_path<T>) CHECK(same_bits(serial, threaded));
            ++seed;
        }
}

TEST_CASE_TEMPLATE("gemm: K == 0 or alpha == 0 scales C by beta and reads neither A nor B", T, float, double)
{
    std::vector<T> c = {1, 2, 3, 4, 5, 6};
    gemm(Trans::no, Trans::no, 2, 3, 0, T(1), static_cast<const T*>(nullptr), 1, static_cast<const T*>(nullptr), 3, T(2), c.data(), 3);
    CHECK(c == std::vector<T>{2, 4, 6, 8, 10, 12});
    gemm(Trans::yes, Trans::yes, 2, 3, 4, T(0), static_cast<const T*>(nullptr), 2, static_cast<const T*>(nullptr), 4, T(0.5), c.data(), 3);
    CHECK(c == std::vector<T>{1, 2, 3, 4, 5, 6});
    c.assign(6, std::numeric_limits<T>::quiet_NaN());
    gemm(Trans::no, Trans::no, 2, 3, 0, T(1), static_cast<const T*>(nullptr), 1, static_cast<const T*>(nullptr), 3, T(0), c.data(), 3);
    CHECK(c == std::vector<T>(6, T(0)));
    gemm(Trans::no, Trans::no, 0, 3, 2, T(1), static_cast<const T*>(nullptr), 2, static_cast<const T*>(nullptr), 3, T(0), c.data(), 3);
}

TEST_CASE("gemm: a hand-computed 2x2 product through every transpose")
{
    // A = [1 2; 3 4], B = [5 6; 7 8]: AB = [19 22; 43 50], A^T B = [26 30; 38 44],
    // A B^T = [17 23; 39 53], A^T B^T = [23 31; 34 46].
    const float a[] = {1, 2, 3, 4}, b[] = {5, 6, 7, 8};
    const float want[4][4] = {{19, 22, 43, 50}, {17, 23, 39, 53}, {26, 30, 38, 44}, {23, 31, 34, 46}};
    for (int t = 0; t < 4; ++t) {
        float c[4] = {};
        gemm(transposes[t][0], transposes[t][1], 2, 2, 2, 1.f, a, 2, b, 2, 0.f, c, 2);
        CAPTURE(t);
        for (int i = 0; i < 4; ++i) CHECK(c[i] == want[t][i]);
    }
}

TEST_CASE_TEMPLATE("gemm: gathered rows give the bits of the same product on their copy, as A, as A transposed and as B", T, float, double)
{
    ThreadPool pool(2);
    struct Case {
        std::size_t rows, seg_len, segments, other;  // gathered (rows, seg_len * segments); the other side's free size
    };
    // Runs shorter and longer than a register and than a K block, ragged rows at the micro-tile edges,
    // one-register-wide C (the 10-row tiles), and products that fan out to the pool.
    const Case cases[] = {{7, 3, 3, 16}, {25, 9, 3, 16}, {100, 48, 3, 16}, {37, 5, 2, 8},   {61, 130, 3, 40},
                          {300, 400, 2, 33}, {1, 7, 4, 3}, {500, 48, 3, 16}, {13, 1, 9, 70}, {240, 96, 3, 64},
                          {20, 1, 70, 10}};  // the last: more runs than the micro-kernel takes (the copied path)
    std::uint64_t seed = 900;
    for (const auto& cs : cases) {
        const std::size_t K = cs.seg_len * cs.segments, stride = cs.seg_len + 5;  // runs spaced apart, like image rows
        const std::size_t span = (cs.segments - 1) * stride + cs.seg_len;
        const auto base = random_vector<T>(cs.rows * 3 + span + 16, seed);
        std::vector<std::size_t> offset(cs.rows);
        Rng rng(seed + 1);
        for (auto& o : offset) o = std::size_t(rng.uniform_double(0, double(cs.rows * 3 + 15)));  // rows overlap, as receptive fields do
        const GatheredRows<T> g{base.data(), offset.data(), cs.seg_len, stride};
        std::vector<T> dense(cs.rows * K);
        g.copy_to(cs.rows, K, dense.data());
        for (std::size_t i = 0; i < cs.rows; ++i)
            for (std::size_t k = 0; k < K; ++k) REQUIRE(dense[i * K + k] == base[offset[i] + k / cs.seg_len * stride + k % cs.seg_len]);
        CAPTURE(cs.rows);
        CAPTURE(cs.seg_len);
        CAPTURE(cs.other);
        for (Trans t : {Trans::no, Trans::yes}) {
            CAPTURE(int(t));
            const T beta = seed % 2 ? T(1) : T(0);
            // As A: C (rows, other) = G (rows, K) * op(B).
            const Problem<T> pa(Trans::no, t, cs.rows, cs.other, K, T(0.5), beta, 3, seed + 2);
            for (ThreadPool* p : {static_cast<ThreadPool*>(nullptr), &pool}) {
                std::vector<T> want = pa.c0, got = pa.c0;
                gemm(Trans::no, t, pa.m, pa.n, K, pa.alpha, dense.data(), K, pa.b.data(), pa.ldb, beta, want.data(), pa.ldc, p);
                gemm(Trans::no, g, t, pa.m, pa.n, K, pa.alpha, pa.b.data(), pa.ldb, beta, got.data(), pa.ldc, p);
                CHECK(same_bits(got, want));
            }
            // As A transposed: C (K, other) = G^T (K, rows) * op(B).
            const Problem<T> pt(Trans::yes, t, K, cs.other, cs.rows, T(1), beta, 1, seed + 4);
            for (ThreadPool* p : {static_cast<ThreadPool*>(nullptr), &pool}) {
                std::vector<T> want = pt.c0, got = pt.c0;
                gemm(Trans::yes, t, pt.m, pt.n, cs.rows, pt.alpha, dense.data(), K, pt.b.data(), pt.ldb, beta, want.data(), pt.ldc, p);
                gemm(Trans::yes, g, t, pt.m, pt.n, cs.rows, pt.alpha, pt.b.data(), pt.ldb, beta, got.data(), pt.ldc, p);
                CHECK(same_bits(got, want));
            }
            // As B: C (other, K) = op(A) (other, rows) * G (rows, K).
            const Problem<T> pb(t, Trans::no, cs.other, K, cs.rows, T(1), beta, 2, seed + 3);
            for (ThreadPool* p : {static_cast<ThreadPool*>(nullptr), &pool}) {
                std::vector<T> want = pb.c0, got = pb.c0;
                gemm(t, Trans::no, pb.m, pb.n, cs.rows, pb.alpha, pb.a.data(), pb.lda, dense.data(), K, beta, want.data(), pb.ldc, p);
                gemm(t, pb.m, pb.n, cs.rows, pb.alpha, pb.a.data(), pb.lda, g, beta, got.data(), pb.ldc, p);
                CHECK(same_bits(got, want));
            }
        }
        ++seed;
    }
}
