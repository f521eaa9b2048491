// Compile-fail: check_same_shape names both shapes in the diagnostic (STYLE.md, "Error messages").
// The compiler-specific lines pin that the static_assert itself shows Expected and Got, not only
// the "in instantiation of" notes.
// expect: parallax: shape mismatch between adjacent components
// expect-gcc: 'std::is_same_v<parallax::Shape<32, 8, 8>, parallax::Shape<64, 8, 8> >' evaluates to false
// expect-clang: requirement 'std::is_same_v<parallax::Shape<32, 8, 8>, parallax::Shape<64, 8, 8>>'
#include "parallax/core/shape.hpp"

struct MyNet {};

int main()
{
#ifdef PARALLAX_SHOULD_FAIL
    static_assert(parallax::check_same_shape<MyNet, parallax::Shape<32, 8, 8>, parallax::Shape<64, 8, 8>>());
#else
    static_assert(parallax::check_same_shape<MyNet, parallax::Shape<32, 8, 8>, parallax::Shape<32, 8, 8>>());
#endif
}
