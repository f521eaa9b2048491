// Compile-fail: a Sequential element that is not a layer config (here `int`) is rejected with the
// Sequential's own message, not with an error deep inside the chain builder.
// expect: parallax::Sequential: every element after the input shape must be a layer config
#include "parallax/layers/linear.hpp"
#include "parallax/nets/sequential.hpp"

int main()
{
#ifdef PARALLAX_SHOULD_FAIL
    [[maybe_unused]] parallax::Sequential<parallax::Shape<4>, parallax::Linear<3>, int> net;
#else
    [[maybe_unused]] parallax::Sequential<parallax::Shape<4>, parallax::Linear<3>, parallax::Linear<2>> net;
#endif
}
