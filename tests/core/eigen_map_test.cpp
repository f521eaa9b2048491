#include "parallax/core/eigen_map.hpp"

#include <doctest/doctest.h>

using namespace parallax;

TEST_CASE("as_matrix views a tensor without copying; writes go through")
{
    Tensor<Shape<2, 3>> t(4);
    for (std::size_t i = 0; i < t.size(); ++i) t[i] = float(i);
    auto m = as_matrix(t);
    CHECK(m.rows() == 4);
    CHECK(m.cols() == 6);
    CHECK(m(1, 2) == t(1, 0, 2));
    auto tokens = as_matrix(t, 2);   // (batch * 2, 3)
    CHECK(tokens.rows() == 8);
    CHECK(tokens(3, 1) == t(1, 1, 1));
    tokens(3, 1) = -1.f;
    CHECK(t(1, 1, 1) == -1.f);
    CHECK(m.data() == t.data());
    const auto& ct = t;
    CHECK(as_matrix(ct).sum() == doctest::Approx(m.sum()));
    CHECK_THROWS_AS(as_matrix(t, 4), Error);   // 4 rows do not divide 6 elements
}

TEST_CASE("as_tensor views an Eigen matrix")
{
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> m(3, 4);
    m.setConstant(2.f);
    auto t = as_tensor<Shape<2, 2>>(m);
    CHECK(t.batch() == 3);
    CHECK(!t.owns());
    t(2, 1, 1) = 5.f;
    CHECK(m(2, 3) == 5.f);
    CHECK_THROWS_AS((as_tensor<Shape<5>>(m)), Error);
}
