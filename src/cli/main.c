// SPDX-License-Identifier: MIT
/// dctcal: calibrate DCT shifts over the clutch's life. One executable, one sub-command per job.
#include <stdio.h>
#include <string.h>

#include "cli/cli.h"
#include "dctcal/interrupt.h"
#include "dctcal_revision.h"

static void usage(FILE *out)
{
    fprintf(out,
            "usage: dctcal COMMAND [ARGS...]\n"
            "\n"
            "commands:\n"
            "  simulate PROBLEM.yaml   simulate one shift; writes trace.csv, metrics.json, shift.png\n"
            "  sweep PROBLEM.yaml      simulate a grid of calibrations; sweep.csv and heat maps\n"
            "  optimize PROBLEM.yaml   search one life point with one method; result.json\n"
            "  calibrate PROBLEM.yaml  search every life stage and life point; calibration tables\n"
            "  compare PROBLEM.yaml    every search method against the dense grid, per stage\n"
            "  synth PROBLEM.yaml      synthetic measured shifts with unmodelled effects switched on\n"
            "  diagnose PROBLEM.yaml MEASURED.csv...  where and why the model departs from measured shifts\n"
            "  blindtest PROBLEM.yaml  the diagnosis checked on synthetic shifts whose effect it is not told\n"
            "  version                 the version and the git revision it was built from (also --version)\n"
            "\n"
            "Run 'dctcal COMMAND --help' for a command's options. Exit codes: 0 success,\n"
            "1 run failure, 2 usage error, 3 bad input file.\n");
}

/// "dctcal VERSION (git REVISION)"; the revision is read at build time (cmake/revision.cmake).
static int print_version(int argc, char **argv)
{
    if (argc > 2) {
        fprintf(stderr, "dctcal %s: unexpected argument '%s' (it takes none)\n", argv[1], argv[2]);
        return DCT_EXIT_USAGE;
    }
    printf("dctcal %s (git %s)\n", DCTCAL_VERSION, DCTCAL_GIT_REVISION);
    return fflush(stdout) == 0 && !ferror(stdout) ? DCT_EXIT_OK : DCT_EXIT_FAILURE;
}

int main(int argc, char **argv)
{
    // Before any thread: every command stops cleanly on SIGINT/SIGTERM/SIGHUP.
    if (dct_interrupt_install() != DCT_OK) {
        fprintf(stderr, "dctcal: cannot set up the signal handling\n");
        return DCT_EXIT_FAILURE;
    }
    if (argc < 2 || strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "help") == 0) {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? DCT_EXIT_USAGE : DCT_EXIT_OK;
    }
    if (strcmp(argv[1], "--version") == 0 || strcmp(argv[1], "version") == 0) {
        return print_version(argc, argv);
    }
    static const struct {
        const char *name;
        int (*run)(int, char **);
    } commands[] = {{"simulate", cmd_simulate}, {"sweep", cmd_sweep}, {"optimize", cmd_optimize},
                    {"calibrate", cmd_calibrate}, {"compare", cmd_compare}, {"synth", cmd_synth},
                    {"diagnose", cmd_diagnose}, {"blindtest", cmd_blindtest}};
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; ++i) {
        if (strcmp(argv[1], commands[i].name) == 0) {
            return commands[i].run(argc - 1, argv + 1);
        }
    }
    fprintf(stderr, "dctcal: unknown command '%s'\n", argv[1]);
    usage(stderr);
    return DCT_EXIT_USAGE;
}
