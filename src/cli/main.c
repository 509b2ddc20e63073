// SPDX-License-Identifier: MIT
/// dctcal: calibrate DCT shifts over the clutch's life. One executable, one sub-command per job.
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "base/mpi_launch.h"
#include "cli/cli.h"
#include "dctcal/interrupt.h"
#include "dctcal_revision.h"

static int cmd_version(const cli_args *a);

/// Every command: `dctcal --help` lists them in this order; cli_dispatch parses and checks
/// the command line against the row before its handler runs.
static const cli_command commands[] = {
    {"simulate", "simulate PROBLEM.yaml", "simulate one shift; writes trace.csv, metrics.json, shift.png", cmd_simulate,
     cli_simulate_help, cli_simulate_options, 1, 1, false},
    {"sweep", "sweep PROBLEM.yaml", "simulate a grid of calibrations; sweep.csv and heat maps", cmd_sweep,
     cli_sweep_help, cli_sweep_options, 1, 1, false},
    {"optimize", "optimize PROBLEM.yaml", "search one life point with one method; result.json", cmd_optimize,
     cli_optimize_help, cli_optimize_options, 1, 1, false},
    {"calibrate", "calibrate PROBLEM.yaml", "search every life stage and life point; calibration tables", cmd_calibrate,
     cli_calibrate_help, cli_calibrate_options, 1, 1, false},
    {"compare", "compare PROBLEM.yaml", "every search method against the dense grid, per stage", cmd_compare,
     cli_compare_help, cli_compare_options, 1, 1, false},
    {"synth", "synth PROBLEM.yaml", "synthetic measured shifts with unmodelled effects switched on", cmd_synth,
     cli_synth_help, cli_synth_options, 1, 1, true},
    {"diagnose", "diagnose PROBLEM.yaml MEASURED.csv...", "where and why the model departs from measured shifts",
     cmd_diagnose, cli_diagnose_help, cli_diagnose_options, 2, -1, true},
    {"identify", "identify PROBLEM.yaml MEASURED.csv...", "the clutch's friction state and life from measured shifts",
     cmd_identify, cli_identify_help, cli_identify_options, 2, -1, true},
    {"recalibrate", "recalibrate PROBLEM.yaml MEASURED.csv...",
     "one vehicle's problem file and table entries from its measured shifts", cmd_recalibrate, cli_recalibrate_help,
     cli_recalibrate_options, 2, -1, true},
    {"blindtest", "blindtest PROBLEM.yaml", "the diagnosis checked on synthetic shifts whose effect it is not told",
     cmd_blindtest, cli_blindtest_help, cli_blindtest_options, 1, 1, true},
    {"version", "version", "the version and the git revision it was built from (also --version)", cmd_version, NULL,
     NULL, 0, 0, false},
};
enum {
    COMMAND_COUNT = sizeof commands / sizeof commands[0]
};

static void usage(FILE *out)
{
    fprintf(out, "usage: dctcal COMMAND [ARGS...]\n\ncommands:\n");
    for (size_t i = 0; i < COMMAND_COUNT; ++i) {
        fprintf(out, "  %-22s  %s\n", commands[i].synopsis, commands[i].summary);
    }
    fprintf(out, "\nRun 'dctcal COMMAND --help' for a command's options. Exit codes: 0 success,\n"
                 "1 run failure, 2 usage error, 3 bad input file.\n");
}

/// "dctcal VERSION (git REVISION)"; the revision is read at build time (cmake/revision.cmake).
static int cmd_version(const cli_args *a)
{
    (void)a;
    cli_say("dctcal %s (git %s)\n", DCTCAL_VERSION, DCTCAL_GIT_REVISION);
    return fflush(stdout) == 0 && !ferror(stdout) ? DCT_EXIT_OK : DCT_EXIT_FAILURE;
}

#ifdef DCTCAL_MPI_BUILD
/// Started by an MPI launcher: becomes the MPI build beside this executable (same program
/// with the MPI batch; this one does not link MPI, which slows every plain run). Returns
/// only when that fails.
static void become_mpi_build(char **argv)
{
    char path[4096];
    ssize_t n = readlink("/proc/self/exe", path, sizeof path - sizeof DCTCAL_MPI_BUILD);
    char *slash = n > 0 ? memchr(path, '/', (size_t)n) : NULL;
    if (slash) {
        path[n] = '\0';
        slash = strrchr(path, '/');
        memcpy(slash + 1, DCTCAL_MPI_BUILD, sizeof DCTCAL_MPI_BUILD);
        execv(path, argv);
    }
    cli_error("dctcal: started by an MPI launcher, but its MPI build '%s' cannot run: %s\n",
              slash ? path : DCTCAL_MPI_BUILD, strerror(errno));
}
#endif

int main(int argc, char **argv)
{
#ifdef DCTCAL_MPI_BUILD
    if (dct_launched_by_mpi()) {
        become_mpi_build(argv);
        return DCT_EXIT_FAILURE;
    }
#endif
    // Before any thread: every command stops cleanly on SIGINT/SIGTERM/SIGHUP.
    if (dct_interrupt_install() != DCT_OK) {
        cli_error("dctcal: cannot set up the signal handling\n");
        return DCT_EXIT_FAILURE;
    }
    // Under an MPI launcher every rank runs this line: rank 0 alone speaks, and only calibrate
    // has an MPI batch (any other command would run once per rank into the same --out).
    bool launched = dct_launched_by_mpi(), speak = !launched || dct_launched_rank() == 0;
    if (argc < 2 || strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "help") == 0) {
        if (speak) usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? DCT_EXIT_USAGE : DCT_EXIT_OK;
    }
    const char *name = strcmp(argv[1], "--version") == 0 ? "version" : argv[1];
    for (size_t i = 0; i < COMMAND_COUNT; ++i) {
        if (strcmp(name, commands[i].name) != 0) continue;
        bool help = argc > 2 && strcmp(argv[2], "--help") == 0;
        if (launched && strcmp(name, "calibrate") != 0 && strcmp(name, "version") != 0 && !help) {
            if (speak)
                cli_error("dctcal %s: started by an MPI launcher, but only 'calibrate' runs over MPI ranks "
                          "(docs/mpi.md): run '%s' without mpirun\n",
                          name, name);
            return DCT_EXIT_USAGE;
        }
        if (!speak && strcmp(name, "version") == 0) return DCT_EXIT_OK; // said by rank 0
        return cli_dispatch(&commands[i], argc - 1, argv + 1);
    }
    if (speak) {
        cli_error("dctcal: unknown command '%s'\n", cli_shown(argv[1]));
        usage(stderr);
    }
    return DCT_EXIT_USAGE;
}
