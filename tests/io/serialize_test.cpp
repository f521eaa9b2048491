#include "parallax/io/serialize.hpp"

#include "parallax/core/random.hpp"
#include "parallax/layers/batch_norm2d.hpp"
#include "parallax/layers/linear.hpp"
#include "parallax/nets/sequential.hpp"

#include <doctest/doctest.h>

#include <cstring>
#include <sstream>
#include <string>
#include <vector>

using namespace parallax;

namespace {
using Net = SequentialLayer<Shape<4>, float, Linear<3>, Linear<2>>;
using Wider = SequentialLayer<Shape<4>, float, Linear<3>, Linear<5>>;
using Normed = SequentialLayer<Shape<2, 2, 3>, double, BatchNorm2d>;

template <class L>
std::vector<float> values(L& net)
{
    std::vector<float> v;
    net.visit_parameters([&](std::string_view, auto& p) { v.insert(v.end(), p.value.data(), p.value.data() + p.size); });
    return v;
}
}  // namespace

TEST_CASE("state_refs: every parameter, then every buffer, in place, with the static dims and dtype")
{
    Net net;
    const auto refs = io::state_refs(net);
    REQUIRE(refs.size() == 4);
    CHECK(refs[0].name == "0.weight");
    CHECK(refs[0].dims == std::vector<std::uint64_t>{3, 4});
    CHECK(refs[0].dtype == 0);
    CHECK(refs[0].bytes == 12 * sizeof(float));
    CHECK(refs[3].name == "1.bias");
    CHECK(refs[3].dims == std::vector<std::uint64_t>{2});
    // In place: writing through the reference changes the net.
    float one = 1.f;
    std::memcpy(refs[3].data + sizeof(float), &one, sizeof(float));
    CHECK(values(net).back() == 1.f);

    Normed bn;
    const auto nrefs = io::state_refs(bn);
    REQUIRE(nrefs.size() == 4);
    CHECK(nrefs[0].name == "0.weight");
    CHECK(nrefs[2].name == "0.running_mean");  // buffers after parameters
    CHECK(nrefs[3].name == "0.running_var");
    CHECK(nrefs[2].dtype == 1);
    CHECK(nrefs[2].bytes == 3 * sizeof(double));
}

TEST_CASE("save_state / load_state: a round trip reproduces every value bit for bit")
{
    Net a, b;
    Rng rng(3);
    a.init(rng);
    std::stringstream s;
    io::save_state(a, s);
    io::load_state(b, s, "memory");
    CHECK(values(a) == values(b));
}

TEST_CASE("restore_state: a record that does not fit is refused before anything is written")
{
    Net a;
    Wider w;
    Rng rng(5);
    a.init(rng);
    w.init(rng);
    const auto before = values(w);
    // The first layer's records fit Wider; the second's do not (2 outputs, not 5).
    const auto records = io::collect_state(a);
    CHECK_THROWS_WITH_AS(io::restore_state(w, records, "a.bin"), doctest::Contains("'1.weight' has shape (2, 3)"), Error);
    CHECK(values(w) == before);

    auto missing = records;
    missing.pop_back();
    Net b;
    b.init(rng);
    const auto b_before = values(b);
    CHECK_THROWS_WITH_AS(io::restore_state(b, missing, "a.bin"), doctest::Contains("no tensor named '1.bias'"), Error);
    CHECK(values(b) == b_before);
}
