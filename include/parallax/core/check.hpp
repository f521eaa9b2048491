// parallax/core/check.hpp: run-time checks of tensor contents, for NaN hunting.
//
// With `ctx.check_finite` set, Sequential and the nets check every layer's output and throw
// parallax::Error naming the component and the first bad element; off by default (it reads every output).
//   parallax::check_finite(y, "parallax::Sequential: layer 3");
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/tensor.hpp"

#include <cmath>
#include <string>
#include <string_view>

namespace parallax {

template <class S, class T>
void check_finite(const Tensor<S, T>& t, std::string_view where)
{
    for (std::size_t i = 0; i < t.size(); ++i)
        if (!std::isfinite(t[i]))
            throw Error(std::string(where) + ": output is not finite (" + std::to_string(double(t[i])) + " at sample " +
                        std::to_string(i / S::size) + ", element " + std::to_string(i % S::size) + ")");
}

}  // namespace parallax
