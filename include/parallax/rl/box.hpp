// parallax/rl/box.hpp: the bounded spaces of observations and actions, as rl sees them.
//
// The simulator defines Box (Gymnasium's Box) for its environments; rl uses the same type so an
// agent checks an environment's spaces at compile time whichever module defined it.
//   static_assert(decltype(Env::action_space)::size == Agent::action_dim);
#pragma once

#include "parallax/sim/box_space.hpp"

namespace parallax::rl {

using sim::Box;
using sim::UniformBox;

}  // namespace parallax::rl
