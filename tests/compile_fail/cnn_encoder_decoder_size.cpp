// Compile-fail: a CNN encoder-decoder on an image whose sides are not multiples of 16.
// expect: parallax::CnnEncoderDecoder: the input height and width must be divisible by 16
#include "parallax/nets/cnn_encoder_decoder.hpp"

int main()
{
#ifdef PARALLAX_SHOULD_FAIL
    [[maybe_unused]] parallax::CnnEncoderDecoder<parallax::Shape<64, 100, 3>, 2> net;
#else
    [[maybe_unused]] parallax::CnnEncoderDecoder<parallax::Shape<64, 96, 3>, 2> net;
#endif
}
