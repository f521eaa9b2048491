// Compile-fail: a Linear layer with no output features.
// expect: parallax::Linear: the number of output features must be > 0
#include "parallax/layers/linear.hpp"

int main()
{
#ifdef PARALLAX_SHOULD_FAIL
    [[maybe_unused]] parallax::Linear<0>::bind<parallax::Shape<4>> layer;
#else
    [[maybe_unused]] parallax::Linear<1>::bind<parallax::Shape<4>> layer;
#endif
}
