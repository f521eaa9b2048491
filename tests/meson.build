# Every tests/<concern>/<header>_test.cpp is one program linked with main.cpp (as in CMake), plus
# the compile-fail cases and one self-containment check per public header.
py = find_program('python3')
cpp = meson.get_compiler('cpp')
root = meson.project_source_root()

test_args = ['-DDOCTEST_CONFIG_SUPER_FAST_ASSERTS', '-DPARALLAX_WORKSPACE_POISON',  # scratch read before written fails
             '-DPARALLAX_TEST_DATA_DIR="@0@"'.format(meson.current_source_dir() / 'data')]
assert(cpp.has_header('doctest/doctest.h'), 'parallax: doctest not found (apt-get install doctest-dev)')
test_main = static_library('parallax_test_main', 'main.cpp', dependencies: parallax_dep, cpp_args: test_args)

test_list = run_command(py, root / 'scripts' / 'list_files.py', meson.current_source_dir(),
  '--suffix', '_test.cpp', '--relative', '--exclude', 'consumers', '--exclude', 'compile_fail',
  '--exclude', 'headers', '--exclude', 'dist', check: true).stdout().strip()
foreach rel : test_list.split('\n')
  if rel != ''
    name = rel.replace('.cpp', '').replace('/', '_')
    exe = executable(name, rel, link_with: test_main, dependencies: parallax_dep, cpp_args: test_args)
    test(name, exe, workdir: meson.current_build_dir(), timeout: 600)
  endif
endforeach

# dist/ under mpiexec with 2 ranks, and a failing rank ending the job (as in tests/CMakeLists.txt).
mpiexec = find_program('mpiexec', 'mpirun', required: false)
if mpi_dep.found() and mpiexec.found()
  doctest_dep = declare_dependency(compile_args: test_args)
  dist_mpi_test = executable('dist_mpi_test', 'dist/mpi_test.cpp', dependencies: [parallax_mpi_dep, doctest_dep])
  mpi_env = {'OMPI_ALLOW_RUN_AS_ROOT': '1', 'OMPI_ALLOW_RUN_AS_ROOT_CONFIRM': '1', 'OMPI_MCA_rmaps_base_oversubscribe': '1'}
  test('dist_mpi_test', mpiexec, args: ['-np', '2', '--oversubscribe', dist_mpi_test], env: mpi_env, is_parallel: false, timeout: 120)
  test('dist_abort', find_program('bash'), args: [files('dist/abort_test.sh'), mpiexec.full_path(), dist_mpi_test], env: mpi_env,
    is_parallel: false, timeout: 120)
endif

# The script-driven checks call the compiler directly with the flags a consumer gets.
check_flags = ['-std=c++20', '-I' + (root / 'include'), '-DEIGEN_DONT_PARALLELIZE', '-Wall', '-Wextra']
if get_option('werror')
  check_flags += '-Werror'
endif
pkgconfig = find_program('pkg-config')
dep_cflags = run_command(pkgconfig, '--cflags', 'eigen3', 'nlohmann_json', 'stb', check: true).stdout().strip()
foreach f : dep_cflags.split(' ')
  # -isystem on a default folder (/usr/include) breaks libstdc++'s #include_next.
  if f.startswith('-I') and f != '-I/usr/include' and f != '-I/usr/local/include'
    check_flags += ['-isystem', f.substring(2)]
  endif
endforeach
cxx = cpp.cmd_array()[-1]  # the compiler itself, not a ccache launcher

cases = run_command(py, root / 'scripts' / 'list_files.py', meson.current_source_dir() / 'compile_fail',
  '--suffix', '.cpp', '--max-depth', '0', check: true).stdout().strip()
foreach c : cases.split('\n')
  if c != ''
    name = c.split('/')[-1].replace('.cpp', '')
    test('compile_fail_' + name, py,
      args: [files('compile_fail/run.py'), '--cxx', cxx, c, '--'] + check_flags,
      suite: 'compile_fail', timeout: 600)
  endif
endforeach

headers = run_command(py, files('headers/run.py'), '--out', '.', '--list', check: true).stdout().strip()
foreach h : headers.split('\n')
  if h != ''
    test('header_' + h.replace('.hpp', '').replace('/', '_'), py,
      args: [files('headers/run.py'), '--cxx', cxx, '--out', meson.current_build_dir() / 'headers', '-j', '1', h,
             '--'] + check_flags,
      suite: 'headers', timeout: 600)
  endif
endforeach
