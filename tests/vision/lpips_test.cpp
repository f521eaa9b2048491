#include "parallax/vision/lpips.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>

using namespace parallax;
using namespace parallax::vision;

namespace {
// scripts/lpips_reference.py's hash_weights, value for value (torch layout, float64 -> float32).
std::uint32_t fnv1a(std::string_view s)
{
    std::uint32_t h = 0x811C9DC5u;
    for (unsigned char c : s) h = (h ^ c) * 0x01000193u;
    return h;
}
std::vector<float> hash_weights(std::string_view name, const std::vector<std::uint64_t>& shape)
{
    std::uint64_t n = 1;
    for (auto d : shape) n *= d;
    std::vector<float> w(n);
    const std::uint64_t salt = fnv1a(name);
    const bool lin = name.substr(0, 3) == "lin", bias = name.size() > 5 && name.substr(name.size() - 5) == ".bias";
    for (std::uint64_t i = 0; i < n; ++i) {
        std::uint64_t h = (i * 2654435761ull + salt) & 0xFFFFFFFFull;
        h ^= h >> 15;
        h = (h * 2246822519ull) & 0xFFFFFFFFull;
        h ^= h >> 13;
        const double u = double(h) / 4294967296.0;
        const double v = lin ? 0.1 * u : bias ? 0.1 * (2 * u - 1) : std::sqrt(6.0 / double(n / shape[0])) * (2 * u - 1);
        w[i] = float(v);
    }
    return w;
}
template <class Model>
io::SafeTensors hashed_state(Model& m)
{
    io::SafeTensors st;
    m.visit_parameters([&](std::string_view name, auto& p) {
        using S = typename std::remove_cvref_t<decltype(p.value)>::shape;
        std::vector<std::uint64_t> dims(S::dims.begin(), S::dims.end());
        if (dims.size() == 4) dims = {dims[0], dims[3], dims[1], dims[2]};  // OHWI -> OIHW
        const auto w = hash_weights(name, dims);
        st.tensors.emplace(std::string(name), io::SafeTensor::from<float>(dims, w.data(), w.size()));
    });
    return st;
}
}  // namespace

TEST_CASE("lpips: state_dict names are the lpips module's")
{
    Lpips<16, 16> l;
    std::vector<std::string> names;
    l.visit_parameters([&](std::string_view n, auto&) { names.emplace_back(n); });
    REQUIRE(names.size() == 13 * 2 + 5);
    CHECK(names[0] == "net.slice1.0.weight");
    CHECK(names[3] == "net.slice1.2.bias");
    CHECK(names[4] == "net.slice2.5.weight");
    CHECK(names[8] == "net.slice3.10.weight");
    CHECK(names[25] == "net.slice5.28.bias");
    CHECK(names[30] == "lin4.model.1.weight");
}

TEST_CASE("lpips: distances match the PyTorch reference with hash-generated weights")
{
    std::ifstream f(std::string(PARALLAX_TEST_DATA_DIR) + "/vision_lpips_golden.json");
    const auto j = nlohmann::json::parse(f);
    using Net = Lpips<16, 24, double>;
    auto net = std::make_unique<Net>();
    const auto rep = io::from_safetensors(*net, hashed_state(*net), "hashed weights");
    CHECK(rep.complete());
    Tensor<Net::in_shape, double> x0(2), x1(2);
    for (std::size_t i = 0; i < x0.size(); ++i) {
        x0[i] = j.at("x0_u8")[i].get<int>() / 255.0;
        x1[i] = j.at("x1_u8")[i].get<int>() / 255.0;
    }
    auto cache = std::make_unique<Net::Cache>();
    ThreadPool pool(2);
    Context ctx{Mode::eval, &pool};
    const auto d = net->distance(x0, x1, *cache, ctx);
    REQUIRE(d.size() == 2);
    CHECK(d[0] == doctest::Approx(j.at("distance")[0].get<double>()).epsilon(1e-9));
    CHECK(d[1] == doctest::Approx(j.at("distance")[1].get<double>()).epsilon(1e-9));
    CHECK(net->distance(x0, x0, *cache, ctx)[1] == 0.0);
}

TEST_CASE("lpips: a weights file that lacks tensors is refused")
{
    Lpips<16, 16> l;
    auto st = hashed_state(l);
    st.tensors.erase("lin2.model.1.weight");
    CHECK_THROWS_WITH_AS(io::from_safetensors(l, st, "partial.safetensors"), doctest::Contains("lin2.model.1.weight"), io::Error);
    CHECK(lpips_not_computed == "LPIPS: not computed (no weights)");
}
