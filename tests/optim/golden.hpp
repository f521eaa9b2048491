// Shared by tests/optim/*_test.cpp: the PyTorch golden file (scripts/make_golden_optim.py) and the
// mock net whose parameters it describes.
#pragma once

#include "parallax/autodiff/param.hpp"
#include "parallax/optim/param_groups.hpp"
#include "parallax/optim/param_list.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace optim_test {

using parallax::Param;
using parallax::Shape;

// The names and shapes of PARAMS in the script: 2-D weight, bias, 1-D norm weight, the Swin table,
// and a 45-element weight so the SIMD body and the scalar tail both run.
template <class T>
struct MockNet {
    using value_type = T;
    Param<Shape<3, 4>, T> w0;
    Param<Shape<3>, T> b0;
    Param<Shape<4>, T> norm;
    Param<Shape<5, 2>, T> table;
    Param<Shape<5, 9>, T> w2;

    template <class F>
    void visit_parameters(F&& f)
    {
        f(std::string_view("0.weight"), w0);
        f(std::string_view("0.bias"), b0);
        f(std::string_view("1.norm.weight"), norm);
        f(std::string_view("1.relative_position_bias_table"), table);
        f(std::string_view("2.weight"), w2);
    }
};

inline const nlohmann::json& golden()
{
    static const nlohmann::json j = [] {
        std::ifstream in(std::string(PARALLAX_TEST_DATA_DIR) + "/optim_golden.json");
        REQUIRE(in.good());
        return nlohmann::json::parse(in);
    }();
    return j;
}

// Writes golden values (by parameter name) into each parameter's value or grad.
template <class T>
void load_into(const parallax::optim::ParamList<T>& params, const nlohmann::json& by_name, bool grads)
{
    for (const auto& p : params) {
        const nlohmann::json& v = by_name.at(p.name);
        REQUIRE(v.size() == p.size);
        for (std::size_t i = 0; i < p.size; ++i) (grads ? p.grad : p.value)[i] = T(v[i].get<double>());
    }
}

template <class T>
void load_initial_values(const parallax::optim::ParamList<T>& params)
{
    const auto& ps = golden().at("params");
    REQUIRE(ps.size() == params.size());
    nlohmann::json by_name;
    for (std::size_t i = 0; i < ps.size(); ++i) {
        CHECK(ps[i].at("name").get<std::string>() == params[i].name);
        by_name[params[i].name] = ps[i].at("value");
    }
    load_into(params, by_name, false);
}

// float: 1e-6 relative (PyTorch float32 vs ours differ by rounding only); double: 1e-12. The absolute
// floor (about one ulp at magnitude 1, where the golden values live) covers entries that cancel to ~0.
template <class T>
constexpr double rel_tol = sizeof(T) == 4 ? 1e-6 : 1e-12;
template <class T>
constexpr double abs_floor = sizeof(T) == 4 ? 1e-7 : 1e-15;

template <class T, class U>
void check_close(std::span<U> got, const nlohmann::json& want, const std::string& what, double rel = rel_tol<T>)
{
    REQUIRE(got.size() == want.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
        const double w = want[i].get<double>(), g = double(got[i]);
        INFO(what << "[" << i << "]: got " << g << ", want " << w);
        CHECK(std::abs(g - w) <= rel * std::abs(w) + abs_floor<T>);
    }
}

}  // namespace optim_test

namespace optim_test {

// The groups a golden case names: "none" (one group) or "weight_decay" (decay, no_decay).
inline std::vector<parallax::optim::ParamGroup> golden_groups(const nlohmann::json& c)
{
    if (c.at("groups") == "none") return {};
    auto g = parallax::optim::weight_decay_groups();
    if (c.contains("no_decay_lr")) g[1].lr = c.at("no_decay_lr").get<double>();
    return g;
}

// Runs the golden case's steps on a MockNet<T> with the optimizer `make(net, case)` builds, then
// checks the parameters after the stored steps and every state tensor by name.
template <class T, class Make>
void check_optimizer_case(const std::string& case_name, Make make)
{
    const auto& c = golden().at("optimizers").at(case_name);
    const auto& res = c.at(sizeof(T) == 4 ? "f32" : "f64");
    MockNet<T> net;
    auto opt = make(net, c);
    load_initial_values(opt.params());
    const auto& grads = golden().at("grads");
    std::size_t next = 0;
    for (std::size_t k = 0; k < grads.size(); ++k) {
        if (!c.at("lrs").is_null()) opt.set_lr(c.at("lrs")[k].get<double>());
        load_into(opt.params(), grads[k], true);
        opt.step();
        const auto& after = res.at("after");
        if (next < after.size() && after[next].at("step").get<std::size_t>() == k + 1) {
            for (const auto& p : opt.params())
                check_close<T>(std::span<const T>(p.value, p.size), after[next].at("values").at(p.name),
                               case_name + " step " + std::to_string(k + 1) + " " + p.name);
            ++next;
        }
    }
    CHECK(next == res.at("after").size());
    const auto& state = res.at("state");
    std::size_t seen = 0;
    opt.visit_state([&](std::string_view name, auto values) {
        using E = typename decltype(values)::element_type;
        const std::string key(name);
        INFO(case_name << " state " << key);
        REQUIRE(state.contains(key));
        if constexpr (std::is_same_v<E, std::uint64_t>) {
            REQUIRE(values.size() == 1);
            CHECK(values[0] == state.at(key).get<std::uint64_t>());
        } else {
            check_close<T>(values, state.at(key), case_name + " " + key);
        }
        ++seen;
    });
    CHECK(seen == state.size());
}

}  // namespace optim_test
