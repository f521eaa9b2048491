// tests/layers/golden.hpp: reads the golden tensors written by scripts/make_golden_*.py.
//
// A text file of records: a line "name rank d0 d1 ...", then one line of float32 values printed
// with 9 significant digits (lossless), in the layout the script says (NHWC for images). Lines
// starting with '#' are comments. Test-only helper: parse errors fail the test.
//   const auto g = golden::load(PARALLAX_TEST_DATA_DIR "/golden_gelu.txt");
//   golden::check_close(y.data(), g.at("y"), 1e-5);
#pragma once

#include <doctest/doctest.h>

#include <cmath>
#include <cstddef>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace golden {

struct Entry {
    std::vector<std::size_t> dims;
    std::vector<double> values;
};

inline std::map<std::string, Entry> load(const std::string& path)
{
    std::ifstream in(path);
    REQUIRE_MESSAGE(in.good(), "cannot open golden file " << path);
    std::map<std::string, Entry> out;
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream head(line);
        std::string name;
        std::size_t rank = 0;
        head >> name >> rank;
        Entry e;
        std::size_t n = 1;
        for (std::size_t k = 0; k < rank; ++k) {
            std::size_t d = 0;
            head >> d;
            e.dims.push_back(d);
            n *= d;
        }
        REQUIRE_MESSAGE(!head.fail(), "bad header line in " << path << ": " << line);
        REQUIRE(std::getline(in, line));
        std::istringstream body(line);
        e.values.resize(n);
        for (auto& v : e.values) body >> v;
        REQUIRE_MESSAGE(!body.fail(), "record '" << name << "' in " << path << " holds fewer than " << n << " values");
        out[name] = std::move(e);
    }
    return out;
}

// |got - want| <= tol (1 + |want|) everywhere; reports the worst element.
template <class T>
void check_close(const T* got, const Entry& want, double tol)
{
    double worst = 0;
    std::size_t at = 0;
    for (std::size_t i = 0; i < want.values.size(); ++i) {
        const double err = std::abs(double(got[i]) - want.values[i]) / (1 + std::abs(want.values[i]));
        if (err > worst) {
            worst = err;
            at = i;
        }
    }
    INFO("worst element " << at << ": got " << double(got[at]) << ", want " << want.values[at]);
    CHECK(worst <= tol);
}

}  // namespace golden
