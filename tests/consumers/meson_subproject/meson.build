# Consumer: parallax as a Meson subproject (subprojects/parallax is a checkout, a wrap or a symlink).
# tests/consumers/run.sh copies this file and ../forward.cpp into a scratch folder and links
# subprojects/parallax to the repository, so nothing is written into the source tree.
project('parallax_consumer_meson', 'cpp', default_options: ['cpp_std=c++20'])
parallax_dep = dependency('parallax', fallback: ['parallax', 'parallax_dep'])
executable('consumer', 'forward.cpp', dependencies: parallax_dep)
