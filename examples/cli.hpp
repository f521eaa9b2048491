// examples/cli.hpp: the command line every example shares.
//
// `--help` prints what the program does, every config key with its default (io::options_help, from
// the config's fields()), an example command line, and exits 0. `--quiet` silences progress output
// (examples/progress.hpp). Everything else goes to io::apply_command_line: `--config FILE`,
// `--key=value`; an unknown key exits 2 with its did-you-mean message, as does a stray argument, and
// so does a value the config's validate() refuses (when it has one).
// `cli::run` is the main of the programs that also run as MPI ranks (built with MPI, started by mpirun).
//   auto cfg = io::config_from_string<Config>(embedded_config);
//   const auto args = cli::parse(cfg, argc, argv, {"render_scene", "Renders ...", "render_scene --seed=3"});
//   int main(int argc, char** argv) { return cli::run("train_x", argc, argv, [&](const cli::World* world) { ... }); }
#pragma once

#include "parallax/core/data_parallel.hpp"
#include "parallax/io/json_config.hpp"
#if PARALLAX_EXAMPLES_MPI
#include "parallax/dist/mpi.hpp"
#endif

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

namespace cli {

struct About {
    std::string_view program;      // the binary's name
    std::string_view description;  // what it does, a few lines
    std::string_view example;      // one example command line (several: separated by '\n')
};

struct Args {
    bool quiet = false;                   // --quiet: no progress bar or progress lines
    std::vector<std::string> positional;  // only when the program takes them (allow_positional)
};

template <class Cfg>
Args parse(Cfg& cfg, int argc, char** argv, const About& about, bool allow_positional = false)
{
    Args args;
    std::vector<const char*> rest;
    for (int i = 0; i < argc; ++i) {
        if (i > 0 && std::string_view(argv[i]) == "--quiet") args.quiet = true;
        else rest.push_back(argv[i]);
    }
    parallax::io::CommandLine cl;
    try {
        cl = parallax::io::apply_command_line(cfg, static_cast<int>(rest.size()), rest.data());
        // A config with a validate() step is checked here, before the program writes anything (issue 18).
        if constexpr (requires { cfg.validate(); })
            if (!cl.help) cfg.validate();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%.*s: %s\n(%.*s --help lists the options)\n", int(about.program.size()), about.program.data(), e.what(),
                     int(about.program.size()), about.program.data());
        std::exit(2);
    }
    if (cl.help) {
        std::string example(about.example);
        for (std::size_t p = 0; (p = example.find('\n', p)) != std::string::npos; p += 3) example.replace(p, 1, "\n  ");
        std::printf("%.*s: %.*s\n\nusage: %.*s [--config FILE.json] [--key=value | --key value ...] [--quiet]%s\n\n"
                    "options, with their defaults (a JSON --config file is applied first, then each --key=value in order):\n%s"
                    "  --quiet  (no progress output)\n\nexample:\n  %s\n",
                    int(about.program.size()), about.program.data(), int(about.description.size()), about.description.data(),
                    int(about.program.size()), about.program.data(), allow_positional ? " [ARGS...]" : "",
                    parallax::io::options_help(cfg).c_str(), example.c_str());
        std::exit(0);
    }
    if (!allow_positional && !cl.positional.empty()) {
        std::fprintf(stderr, "%.*s: unexpected argument '%s' (options are --key=value; %.*s --help lists them)\n", int(about.program.size()),
                     about.program.data(), cl.positional.front().c_str(), int(about.program.size()), about.program.data());
        std::exit(2);
    }
    args.positional = std::move(cl.positional);
    return args;
}

// Started by mpirun (Open MPI sets OMPI_COMM_WORLD_SIZE; MPICH and Slurm PMI_SIZE): the programs that
// can run as MPI ranks initialise MPI only then, so the same binary also runs alone as before.
inline bool launched_by_mpirun() { return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE"); }

#if PARALLAX_EXAMPLES_MPI
using World = parallax::dist::Communicator;  // mpirun's ranks
#else
struct World {};  // a build without MPI: never passed, only named
#endif

enum class MpiThreads { funneled, multiple };  // multiple: threads besides main call MPI too

// The main of a program that can run as MPI ranks. Built with MPI and started by mpirun: MPI starts
// (at `threads`) and program(&world) runs on every rank; a failing rank ends the job with its message
// (dist::run_ranks), so no rank waits forever. Otherwise program(nullptr) runs as one process and an
// exception ends it with "name: message" and exit status 1.
template <class F>
int run(std::string_view name, [[maybe_unused]] int argc, [[maybe_unused]] char** argv, F&& program,
        [[maybe_unused]] MpiThreads threads = MpiThreads::funneled)
{
#if PARALLAX_EXAMPLES_MPI
    if (launched_by_mpirun()) {
        parallax::dist::Environment env(argc, argv, threads == MpiThreads::multiple ? MPI_THREAD_MULTIPLE : MPI_THREAD_FUNNELED);
        const World world;
        return parallax::dist::run_ranks(world, [&] { return program(&world); });
    }
#endif
    try {
        return program(static_cast<const World*>(nullptr));
    } catch (const std::exception& e) {  // on a terminal, past a progress bar's unfinished line
        std::fprintf(stderr, "%s%.*s: %s\n", isatty(STDERR_FILENO) ? "\n" : "", int(name.size()), name.data(), e.what());
        return 1;
    }
}

// The data-parallel group of the ranks; one process (world null, or no MPI): the default group.
inline parallax::DataParallel data_parallel([[maybe_unused]] const World* world)
{
#if PARALLAX_EXAMPLES_MPI
    if (world) return parallax::dist::data_parallel(*world);
#endif
    return {};
}

}  // namespace cli
