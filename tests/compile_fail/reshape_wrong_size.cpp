// Compile-fail: a reshape must keep the number of elements per sample (6 -> 5 here).
// expect: parallax::Tensor::reshape: the new shape must hold as many elements per sample
#include "parallax/core/tensor.hpp"

int main()
{
    parallax::Tensor<parallax::Shape<2, 3>> t(1);
#ifdef PARALLAX_SHOULD_FAIL
    [[maybe_unused]] auto v = t.reshape<parallax::Shape<5>>();
#else
    [[maybe_unused]] auto v = t.reshape<parallax::Shape<3, 2>>();
#endif
}
