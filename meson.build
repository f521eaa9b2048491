# parallax for Meson: `parallax_dep` for users (as a subproject or from a wrap), and the same test
# suite as CMake when built on its own. Meson does not glob, so the test lists come from
# scripts/list_files.py at configure time: after adding a test, `meson setup --reconfigure`.
project('parallax', 'cpp',
  version: '0.1.0',
  license: 'MIT',
  meson_version: '>=0.63',
  default_options: ['cpp_std=c++20', 'warning_level=2', 'optimization=1', 'debug=false'])

eigen_dep = dependency('eigen3', version: '>=3.3', include_type: 'system')
json_dep = dependency('nlohmann_json', version: '>=3', include_type: 'system')
xsimd_dep = dependency('xsimd', required: false, include_type: 'system')  # headers only; /usr/include otherwise
threads_dep = dependency('threads')
# stb's .pc also links a prebuilt -lstb that parallax never needs: take its include folder only.
stb_incdir = dependency('stb').get_variable(pkgconfig: 'includedir')

parallax_dep = declare_dependency(
  include_directories: [include_directories('include'), include_directories(stb_incdir, is_system: true)],
  dependencies: [eigen_dep, json_dep, xsimd_dep, threads_dep],
  # Eigen must not start threads of its own: parallax cuts work across its own pool.
  compile_args: ['-DEIGEN_DONT_PARALLELIZE'])
meson.override_dependency('parallax', parallax_dep)

# parallax_mpi_dep: parallax and MPI, for programs that include parallax/dist/mpi.hpp (when an MPI is found).
mpi_dep = dependency('mpi', language: 'cpp', required: false)
if mpi_dep.found()
  parallax_mpi_dep = declare_dependency(dependencies: [parallax_dep, mpi_dep])
  meson.override_dependency('parallax-mpi', parallax_mpi_dep)
endif

install_subdir('include/parallax', install_dir: get_option('includedir'))

if not meson.is_subproject()
  subdir('tests')
endif
