#include "parallax/optim/sgd.hpp"

#include "parallax/optim/concepts.hpp"

#include "golden.hpp"

#include <doctest/doctest.h>

using namespace parallax;
using namespace parallax::optim;
using optim_test::MockNet;

namespace {
template <class T>
auto make_sgd(MockNet<T>& net, const nlohmann::json& c)
{
    const auto& o = c.at("options");
    SGDOptions opts{.lr = o.at("lr"), .momentum = o.at("momentum"), .dampening = o.at("dampening"),
                    .weight_decay = o.at("weight_decay"), .nesterov = o.at("nesterov")};
    return SGD(net, opts, optim_test::golden_groups(c));
}
}  // namespace

TEST_CASE_TEMPLATE("SGD: matches torch.optim.SGD (momentum, weight-decay groups)", T, float, double)
{
    static_assert(Optimizer<SGD<T>>);
    optim_test::check_optimizer_case<T>("sgd_momentum", make_sgd<T>);
}

TEST_CASE_TEMPLATE("SGD: matches torch.optim.SGD (nesterov)", T, float, double)
{
    optim_test::check_optimizer_case<T>("sgd_nesterov", make_sgd<T>);
}

TEST_CASE_TEMPLATE("SGD: matches torch.optim.SGD (dampening: the first step copies d_p)", T, float, double)
{
    optim_test::check_optimizer_case<T>("sgd_dampening", make_sgd<T>);
}

TEST_CASE("SGD: plain step by hand, no state without momentum")
{
    MockNet<double> net;
    net.w0.value.fill(1.0);
    net.w0.grad.fill(0.5);
    SGD opt(net, {.lr = 0.1, .weight_decay = 0.2});
    opt.step();
    CHECK(net.w0.value[0] == doctest::Approx(1.0 - 0.1 * (0.5 + 0.2 * 1.0)).epsilon(1e-15));
    std::size_t buffers = 0, counters = 0;
    opt.visit_state([&](std::string_view, auto s) {
        if constexpr (std::is_same_v<typename decltype(s)::element_type, std::uint64_t>) ++counters;
        else ++buffers;
    });
    CHECK(buffers == 0);
    CHECK(counters == 5);
    CHECK(opt.steps() == 1);
}

TEST_CASE("SGD: rejects nesterov without momentum")
{
    MockNet<float> net;
    CHECK_THROWS_AS(SGD(net, {.lr = 0.1, .nesterov = true}), parallax::Error);
    CHECK_THROWS_AS(SGD(net, {.lr = 0.1, .momentum = 0.9, .dampening = 0.1, .nesterov = true}), parallax::Error);
}
