#include "parallax/optim/param_list.hpp"

#include "parallax/layers/linear.hpp"
#include "parallax/nets/sequential.hpp"

#include <doctest/doctest.h>

#include <vector>

using namespace parallax;
using namespace parallax::optim;

TEST_CASE("ParamList: names, sizes, shapes and padded offsets from visit_parameters")
{
    using Net = Sequential<Shape<5>, Linear<3>, Linear<70, false>>;
    Net net;
    ParamList params(net);
    static_assert(std::is_same_v<decltype(params), ParamList<float>>);
    REQUIRE(params.size() == 3);
    CHECK(params[0].name == "0.weight");
    CHECK(params[1].name == "0.bias");
    CHECK(params[2].name == "1.weight");
    CHECK(params[0].size == 15);
    CHECK(params[2].size == 210);
    CHECK(params[0].rank() == 2);
    CHECK(params[0].shape[0] == 3);
    CHECK(params[0].shape[1] == 5);
    CHECK(params[1].rank() == 1);
    CHECK(params.numel() == parameter_count(net));
    CHECK(params[0].offset == 0);
    CHECK(params[1].offset == 64);
    CHECK(params[2].offset == 128);
    CHECK(params.padded_size() == 128 + 256);
    CHECK(params[2].value == net.get<1>().weight.value.data());
    CHECK(params[2].grad == net.get<1>().weight.grad.data());
    CHECK(params.find("0.bias") == 1);
    CHECK(params.find("nope") == 3);

    ParamList<float> two(net, "pi");
    LinearLayer<Shape<2>, 2> head;
    two.add(head, "vf");
    CHECK(two[0].name == "pi.0.weight");
    CHECK(two[3].name == "vf.weight");
    CHECK_THROWS_AS(two.add(head, "again"), parallax::Error);  // the same Param twice

    net.get<0>().bias.grad.fill(1.f);
    params.zero_grad();
    CHECK(net.get<0>().bias.grad[2] == 0.f);
}

TEST_CASE("ParamList: for_range covers every real element once, skipping padding")
{
    using Net = Sequential<Shape<5>, Linear<3>, Linear<70, false>>;
    Net net;
    ParamList<float> params(net);
    for (std::size_t block : {64u, 128u, 192u, 1024u}) {
        std::vector<int> hits(params.padded_size(), 0);
        for (std::size_t b = 0; b < params.padded_size(); b += block)
            params.for_range(b, std::min(b + block, params.padded_size()), [&](std::size_t i, std::size_t lo, std::size_t hi) {
                CHECK(hi <= params[i].size);
                for (std::size_t k = lo; k < hi; ++k) ++hits[params[i].offset + k];
            });
        for (std::size_t i = 0; i < params.size(); ++i)
            for (std::size_t k = 0; k < params[i].offset + 64 && k < params.padded_size(); ++k) {
                if (k < params[i].offset) continue;
                const bool real = k < params[i].offset + params[i].size;
                if (i + 1 < params.size() && k >= params[i + 1].offset) break;
                CHECK(hits[k] == (real ? 1 : 0));
            }
    }
}
