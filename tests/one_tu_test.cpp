// The whole library from one TU: only the umbrella header is included (STYLE.md, "Compile-time
// budget"). scripts/test.sh times this file's compilation against a budget, so it stays a small
// program that touches a few pieces, not a second copy of the unit tests: a Sequential forward
// and backward step (against hand-written matrix products), Rng streams, and a ThreadPool.
#include <parallax/parallax.hpp>

#include <doctest/doctest.h>

#include <atomic>
#include <vector>

namespace px = parallax;

namespace {
using Net = px::SequentialLayer<px::Shape<3>, double, px::Linear<4>, px::Linear<2>>;
static_assert(px::Layer<Net>);
static_assert(std::is_same_v<Net::out_shape, px::Shape<2>>);

double w1(const Net& n, std::size_t o, std::size_t i) { return n.get<0>().weight.value(0, o, i); }
double w2(const Net& n, std::size_t o, std::size_t i) { return n.get<1>().weight.value(0, o, i); }
}  // namespace

TEST_CASE("one TU: Sequential forward and backward match explicit matrix products")
{
    px::Rng rng(7);
    Net net;
    net.init(rng);
    const std::size_t batch = 2;
    px::Tensor<px::Shape<3>, double> x(batch);
    px::fill_normal(x, rng, 0.0, 1.0);
    px::Tensor<px::Shape<2>, double> y, r(batch);
    px::fill_normal(r, rng, 0.0, 1.0);  // loss = sum(y * r), so dL/dy = r

    px::ThreadPool pool(2);
    px::Context ctx;
    ctx.pool = &pool;
    ctx.mode = px::Mode::train;
    Net::Cache cache;
    net.forward(x, y, cache, ctx);
    REQUIRE(y.batch() == batch);
    px::zero_grad(net);
    px::Tensor<px::Shape<3>, double> dx;
    net.backward(x, y, r, dx, cache, ctx);
    REQUIRE(dx.batch() == batch);

    const auto& b1 = net.get<0>().bias.value;
    const auto& b2 = net.get<1>().bias.value;
    for (std::size_t b = 0; b < batch; ++b) {
        double h[4], dh[4] = {0, 0, 0, 0};
        for (std::size_t o = 0; o < 4; ++o) {
            h[o] = b1[o];
            for (std::size_t i = 0; i < 3; ++i) h[o] += w1(net, o, i) * x(b, i);
        }
        for (std::size_t o = 0; o < 2; ++o) {
            double v = b2[o];
            for (std::size_t i = 0; i < 4; ++i) v += w2(net, o, i) * h[i];
            CHECK(y(b, o) == doctest::Approx(v).epsilon(1e-12));
            for (std::size_t i = 0; i < 4; ++i) dh[i] += w2(net, o, i) * r(b, o);
        }
        for (std::size_t i = 0; i < 3; ++i) {
            double v = 0;
            for (std::size_t o = 0; o < 4; ++o) v += w1(net, o, i) * dh[o];
            CHECK(dx(b, i) == doctest::Approx(v).epsilon(1e-12));
        }
    }
    // First layer's weight gradient, summed over the batch: dW1 = sum_b dh_b x_b^T.
    for (std::size_t o = 0; o < 4; ++o)
        for (std::size_t i = 0; i < 3; ++i) {
            double g = 0;
            for (std::size_t b = 0; b < batch; ++b) {
                double dh = 0;
                for (std::size_t k = 0; k < 2; ++k) dh += w2(net, k, o) * r(b, k);
                g += dh * x(b, i);
            }
            CHECK(net.get<0>().weight.grad(0, o, i) == doctest::Approx(g).epsilon(1e-12));
        }

    // One plain gradient step lowers a loss that is linear in y, for a small enough rate.
    auto loss = [&] {
        px::Tensor<px::Shape<2>, double> out;
        Net::Cache c;
        net.forward(x, out, c, ctx);
        double l = 0;
        for (std::size_t k = 0; k < out.size(); ++k) l += out[k] * r[k];
        return l;
    };
    const double before = loss();
    net.visit_parameters([](std::string_view, auto& p) {
        for (std::size_t k = 0; k < p.size; ++k) p.value[k] -= 1e-3 * p.grad[k];
    });
    CHECK(loss() < before);
}

TEST_CASE("one TU: Rng streams are reproducible and split by key")
{
    px::Rng a(42), b(42), c(43);
    std::vector<std::uint64_t> sa, sb, sc;
    for (int i = 0; i < 8; ++i) {
        sa.push_back(a.next_u64());
        sb.push_back(b.next_u64());
        sc.push_back(c.next_u64());
    }
    CHECK(sa == sb);
    CHECK(sa != sc);
    // split(k) depends on the key, not on how much the parent has drawn.
    px::Rng fresh(5), used(5);
    for (int i = 0; i < 100; ++i) used.next_u64();
    CHECK(fresh.split(3).next_u64() == used.split(3).next_u64());
    CHECK(fresh.split(3).next_u64() != fresh.split(4).next_u64());
    double sum = 0;
    px::Rng u(1);
    for (int i = 0; i < 20000; ++i) {
        const float v = u.uniform();
        REQUIRE(v >= 0.f);
        REQUIRE(v < 1.f);
        sum += v;
    }
    CHECK(sum / 20000 == doctest::Approx(0.5).epsilon(0.02));
}

TEST_CASE("one TU: ThreadPool covers a range exactly once, in order-independent chunks")
{
    px::ThreadPool pool(3);
    CHECK(pool.size() == 3);
    const std::size_t n = 1001;
    std::vector<std::atomic<int>> hits(n);
    std::vector<std::size_t> sq(n, 0);
    pool.parallel_for(n, [&](std::size_t i0, std::size_t i1) {
        for (std::size_t i = i0; i < i1; ++i) {
            hits[i].fetch_add(1);
            sq[i] = i * i;
        }
    });
    for (std::size_t i = 0; i < n; ++i) {
        REQUIRE(hits[i].load() == 1);
        REQUIRE(sq[i] == i * i);
    }
}
