#include "parallax/optim/param_groups.hpp"

#include "parallax/optim/adamw.hpp"

#include "golden.hpp"

#include <doctest/doctest.h>

using namespace parallax;
using namespace parallax::optim;
using optim_test::MockNet;

TEST_CASE("weight_decay_groups: the thesis rule (1-D and .bias exempt, the table decays)")
{
    MockNet<float> net;
    ParamList<float> params(net);
    const auto groups = weight_decay_groups();
    REQUIRE(groups.size() == 2);
    CHECK(groups[0].name == "decay");
    CHECK(groups[1].name == "no_decay");
    const auto g = assign_groups(params, groups);
    // 0.weight, 0.bias, 1.norm.weight, 1.relative_position_bias_table, 2.weight
    CHECK(g == std::vector<std::size_t>{0, 1, 1, 0, 0});

    AdamW opt(net, {.lr = 5e-4, .weight_decay = 0.05}, groups);
    CHECK(opt.group_count() == 2);
    CHECK(opt.weight_decay(0) == 0.05);
    CHECK(opt.weight_decay(1) == 0.0);
    CHECK(opt.lr(1) == 5e-4);
    opt.set_lr(1, 1e-4);
    CHECK(opt.lr(0) == 5e-4);
    CHECK(opt.lr(1) == 1e-4);
    opt.set_lr(2e-4);
    CHECK(opt.lr(0) == 2e-4);
    CHECK(opt.lr(1) == 2e-4);
}

TEST_CASE("weight_decay_groups: official Swin's keyword exempts the relative position table")
{
    MockNet<float> net;
    ParamList<float> params(net);
    const auto g = assign_groups(params, weight_decay_groups({"relative_position_bias_table"}));
    CHECK(g == std::vector<std::size_t>{0, 1, 1, 1, 0});
    const std::size_t d2[] = {4, 4};
    CHECK(is_no_decay("encoder.bias", d2));
    CHECK(is_no_decay("bias", d2));
    CHECK_FALSE(is_no_decay("encoder.bias_proj", d2));
    const std::size_t d1[] = {7};
    CHECK(is_no_decay("anything", d1));
}

TEST_CASE("ParamGroup: custom predicates, order, overrides, and a parameter no group takes")
{
    MockNet<double> net;
    ParamList<double> params(net);
    std::vector<ParamGroup> groups(3);
    groups[0] = {"norms", [](std::string_view n, auto) { return n.find("norm") != std::string_view::npos; }, 1e-2, 0.0};
    groups[1] = {"rest", {}, {}, {}};
    groups[2] = {"matrices", [](std::string_view, std::span<const std::size_t> s) { return s.size() == 2; }, {}, 0.3};
    CHECK(assign_groups(params, groups) == std::vector<std::size_t>{2, 1, 0, 2, 2});
    AdamW opt(params, {.lr = 1e-3, .weight_decay = 0.1}, groups);
    CHECK(opt.lr(0) == 1e-2);
    CHECK(opt.lr(2) == 1e-3);
    CHECK(opt.weight_decay(1) == 0.1);
    CHECK(opt.weight_decay(2) == 0.3);
    CHECK(opt.group_name(2) == "matrices");

    std::vector<ParamGroup> only_matrices(1);
    only_matrices[0] = groups[2];
    CHECK_THROWS_AS(assign_groups(params, only_matrices), parallax::Error);
    CHECK(assign_groups(params, {}) == std::vector<std::size_t>(5, 0));
}
