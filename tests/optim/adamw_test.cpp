#include "parallax/optim/adamw.hpp"

#include "parallax/core/random.hpp"
#include "parallax/layers/linear.hpp"
#include "parallax/optim/concepts.hpp"
#include "parallax/optim/losses.hpp"

#include "golden.hpp"

#include <doctest/doctest.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <map>
#include <new>
#include <vector>

// Counts heap allocations, to show step() makes none (this program's operator new). GCC 12 takes the
// replaced pair for a mismatch once it inlines them (-Wmismatched-new-delete); they do match.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t n)
{
    ++g_allocations;
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void* operator new(std::size_t n, std::align_val_t a)
{
    ++g_allocations;
    const std::size_t al = static_cast<std::size_t>(a);
    if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
    throw std::bad_alloc();
}
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

using namespace parallax;
using namespace parallax::optim;
using optim_test::MockNet;

namespace {
template <class T>
auto make_adamw(MockNet<T>& net, const nlohmann::json& c)
{
    const auto& o = c.at("options");
    AdamWOptions opts{.lr = o.at("lr"), .beta1 = o.at("beta1"), .beta2 = o.at("beta2"), .eps = o.at("eps"),
                      .weight_decay = o.at("weight_decay")};
    return AdamW(net, opts, optim_test::golden_groups(c));
}

// Bits of every parameter value and state buffer, for exact comparisons.
template <class Net, class Opt>
std::vector<float> snapshot(Net& net, Opt& opt)
{
    std::vector<float> out;
    net.visit_parameters([&](std::string_view, auto& p) { out.insert(out.end(), p.value.begin(), p.value.end()); });
    opt.visit_state([&](std::string_view, auto s) {
        for (auto v : s) out.push_back(float(v));
    });
    return out;
}
}  // namespace

TEST_CASE_TEMPLATE("AdamW: matches torch.optim.AdamW (thesis groups, lr set before every step)", T, float, double)
{
    static_assert(Optimizer<AdamW<T>>);
    optim_test::check_optimizer_case<T>("adamw", make_adamw<T>);
}

TEST_CASE("AdamW: options default to torch.optim.AdamW's")
{
    const AdamWOptions o;  // Adam and AdamW share one options template: only weight_decay's default differs
    CHECK(std::vector<double>{o.lr, o.beta1, o.beta2, o.eps, o.weight_decay} == std::vector<double>{1e-3, 0.9, 0.999, 1e-8, 0.01});
}

TEST_CASE_TEMPLATE("AdamW: matches torch.optim.AdamW (PPO settings, other betas)", T, float, double)
{
    optim_test::check_optimizer_case<T>("adamw_ppo", make_adamw<T>);
}

TEST_CASE("AdamW: decay is decoupled (zero gradient still shrinks the weights)")
{
    MockNet<double> net;
    net.w0.value.fill(2.0);
    AdamW opt(net, {.lr = 0.1, .weight_decay = 0.5});
    opt.step();  // g = 0: m = v = 0, the update is 0 / (0 + eps) = 0, only the decay acts
    CHECK(net.w0.value[0] == doctest::Approx(2.0 * (1 - 0.1 * 0.5)).epsilon(1e-15));
}

TEST_CASE("AdamW: trains a tiny linear regression")
{
    using Net = LinearLayer<Shape<4>, 2, true, float>;
    Net net, teacher;
    Rng rng(11);
    net.init(rng);
    teacher.init(rng);
    Tensor<Shape<4>> x(64);
    fill_normal(x, rng, 0.f, 1.f);
    Tensor<Shape<2>> target, y, dy;
    Tensor<Shape<4>> dx;
    Net::Cache cache;
    Context ctx;
    teacher.forward(x, target, cache, ctx);
    AdamW opt(net, {.lr = 0.05, .weight_decay = 1e-4}, weight_decay_groups());
    CHECK(opt.group_of(0) == 0);  // weight decays
    CHECK(opt.group_of(1) == 1);  // bias does not
    double first = 0, last = 0;
    for (int it = 0; it < 300; ++it) {
        net.forward(x, y, cache, ctx);
        const double loss = mse_loss(y, target, dy);
        if (it == 0) first = loss;
        last = loss;
        opt.zero_grad();
        net.backward(x, y, dy, dx, cache, ctx);
        opt.step();
    }
    INFO("loss " << first << " -> " << last);
    CHECK(first > 0.1);
    CHECK(last < 1e-3 * first);
}

TEST_CASE("AdamW: the same bits with 1 and 3 threads, and a restored state continues exactly")
{
    // 2 * (128*300 + 300) > 2 blocks, so the pool really splits the work.
    using Net = LinearLayer<Shape<128>, 300, true, float>;
    auto run = [](ThreadPool* pool, int steps, Net& net, AdamW<float>& opt) {
        for (int k = 0; k < steps; ++k) {
            Rng r = Rng(5).split(std::uint64_t(k));
            net.visit_parameters([&](std::string_view, auto& p) { fill_normal(p.grad, r, 0.f, 1.f); });
            opt.set_pool(pool);
            opt.step();
        }
    };
    Rng rng(3);
    Net a;
    a.init(rng);
    Net b = a, c = a;
    ThreadPool pool(3);
    AdamW opt_a(a, {.lr = 1e-2}, weight_decay_groups());
    AdamW opt_b(b, {.lr = 1e-2}, weight_decay_groups(), &pool);
    run(nullptr, 4, a, opt_a);
    run(&pool, 4, b, opt_b);
    const auto sa = snapshot(a, opt_a), sb = snapshot(b, opt_b);
    REQUIRE(sa.size() == sb.size());
    CHECK(std::memcmp(sa.data(), sb.data(), sa.size() * sizeof(float)) == 0);

    // Checkpoint after 2 steps through visit_state, restore into a fresh optimizer, go on for 2.
    AdamW opt_c(c, {.lr = 1e-2}, weight_decay_groups());
    run(nullptr, 2, c, opt_c);
    std::map<std::string, std::vector<double>> saved;
    opt_c.visit_state([&](std::string_view name, auto s) { saved[std::string(name)].assign(s.begin(), s.end()); });
    CHECK(saved.count("weight.exp_avg") == 1);
    CHECK(saved.count("bias.exp_avg_sq") == 1);
    CHECK(saved.at("weight.step") == std::vector<double>{2.0});
    Net d = c;
    AdamW opt_d(d, {.lr = 1e-2}, weight_decay_groups());
    opt_d.visit_state([&](std::string_view name, auto s) {
        const auto& v = saved.at(std::string(name));
        REQUIRE(v.size() == s.size());
        for (std::size_t i = 0; i < s.size(); ++i) s[i] = static_cast<typename decltype(s)::element_type>(v[i]);
    });
    CHECK(opt_d.steps() == 2);
    // Run both remaining steps with the same gradients as steps 2 and 3 of the uninterrupted run.
    auto run_from = [](int first, int steps, Net& net, AdamW<float>& opt) {
        for (int k = first; k < first + steps; ++k) {
            Rng r = Rng(5).split(std::uint64_t(k));
            net.visit_parameters([&](std::string_view, auto& p) { fill_normal(p.grad, r, 0.f, 1.f); });
            opt.step();
        }
    };
    run_from(2, 2, d, opt_d);
    const auto sd = snapshot(d, opt_d);
    REQUIRE(sd.size() == sa.size());
    CHECK(std::memcmp(sd.data(), sa.data(), sa.size() * sizeof(float)) == 0);
}

TEST_CASE("AdamW: step() and zero_grad() do not allocate, with or without a pool")
{
    using Net = LinearLayer<Shape<128>, 300, true, float>;
    Net net;
    Rng rng(9);
    net.init(rng);
    net.visit_parameters([&](std::string_view, auto& p) { fill_normal(p.grad, rng, 0.f, 1.f); });
    ThreadPool pool(2);
    AdamW opt(net, {.lr = 1e-3}, weight_decay_groups(), &pool);
    opt.step();  // warm
    const long before = g_allocations.load();
    for (int k = 0; k < 3; ++k) opt.step();
    opt.set_pool(nullptr);
    opt.step();
    opt.zero_grad();
    CHECK(g_allocations.load() == before);
}
