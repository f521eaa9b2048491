// Compile-fail: a CNN U-Net on an image whose sides are not multiples of 16 (four 2x2 max-pools).
// expect: parallax::CnnUNet: the input height and width must be divisible by 16
#include "parallax/nets/cnn_unet.hpp"

int main()
{
#ifdef PARALLAX_SHOULD_FAIL
    [[maybe_unused]] parallax::CnnUNet<parallax::Shape<72, 64, 3>, 2> net;
#else
    [[maybe_unused]] parallax::CnnUNet<parallax::Shape<80, 64, 3>, 2> net;
#endif
}
