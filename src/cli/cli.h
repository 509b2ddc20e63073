// SPDX-License-Identifier: MIT
/// Shared pieces of the dctcal command-line tool.
#ifndef DCTCAL_CLI_H
#define DCTCAL_CLI_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "base/printf_check.h"
#include "dctcal/effects.h"
#include "dctcal/measured.h"
#include "dctcal/model.h"
#include "dctcal/problem.h"
#include "dctcal/sim.h"
#include "dctcal/variant.h"

/// Exit codes of every command (docs/cli.md).
enum {
    DCT_EXIT_OK = 0,
    DCT_EXIT_FAILURE = 1, ///< the run failed (solver, output could not be written)
    DCT_EXIT_USAGE = 2,   ///< bad command line
    DCT_EXIT_INPUT = 3,   ///< bad input file
};

/// One option of a command (its long name, without "--"); every command also knows --help.
typedef struct cli_option {
    const char *name;
    bool takes_value; ///< --name VALUE; false for a flag
} cli_option;

/// A parsed command line: positional arguments and --key value / --flag options, in the
/// order given (unknown options too, each with the value it took, so that cli_check_known
/// names them once --help was honoured). The arrays hold as many entries as the command
/// line has (no cap); they point into argv and into one block owned by the parser for the
/// rest of the process (one command line per run: a second cli_parse frees the first one's
/// block).
typedef struct cli_args {
    const char *command;
    const char **positional;
    int positional_count;
    const char **keys;
    const char **values; ///< NULL for flags
    int option_count;
} cli_args;

/// One sub-command of the table in main.c: the name, its `dctcal --help` line, the handler,
/// the `--help` text, its options and what the command line must hold besides them.
typedef struct cli_command {
    const char *name;
    const char *synopsis; ///< "simulate PROBLEM.yaml": the first column of `dctcal --help`
    const char *summary;  ///< the second column
    int (*run)(const cli_args *a);
    const char *help;          ///< `dctcal NAME --help` (on stderr after a wrong command line)
    const cli_option *options; ///< ends with {NULL}; NULL: the command takes no argument at all
    int min_positional;        ///< positional arguments, at least
    int max_positional;        ///< at most; -1: no limit
    bool needs_out;            ///< --out is required
} cli_command;

/// Physical ranges of the numeric options (docs/cli.md#numeric-options), enforced with exit 2.
#define CLI_MAX_LIFE_KM        1e7   ///< --life-km (and --life-engagements / engagements_per_km)
#define CLI_MIN_CONTROL        1e-3  ///< --rise-rate, --max-pressure: > 0 (then the problem's range)
#define CLI_MAX_RISE_RATE      1e5   ///< bar/s
#define CLI_MAX_PRESSURE       1e3   ///< bar
#define CLI_MIN_REGULARISATION 1e-4  ///< --regularisation, rad/s
#define CLI_MAX_REGULARISATION 100.0 ///< rad/s
#define CLI_MAX_NOISE_RPM      200.0 ///< --noise-rpm: a speed sensor's noise, rpm
#define CLI_MAX_PERTURB        0.3   ///< --perturb: fraction of a plant parameter
#define CLI_MIN_DAMPING_SCALE  0.1   ///< --damping-scale: factor on every damping coefficient
#define CLI_MAX_DAMPING_SCALE  10.0

/// Reads argv after the command name with getopt_long: long options only, each at most
/// once but --effect and --set, options and positional arguments in any order. A word not
/// starting with "--", and "--" itself, is positional; an unknown option, an abbreviation
/// or --key=value is an unknown option that takes the next word as its value. Returns
/// false and prints a message on a missing value or a repeated option.
bool cli_parse(const char *command, int argc, char **argv, const cli_option *options, cli_args *out);
/// Runs `cmd` on argv (argv[0] is the command's name as typed): parses, answers --help,
/// refuses unknown options and a wrong positional count (exit 2), then calls cmd->run.
int cli_dispatch(const cli_command *cmd, int argc, char **argv);
/// Value of an option, or NULL (of a repeatable one, the last).
const char *cli_get(const cli_args *a, const char *key);
bool cli_flag(const cli_args *a, const char *key);
/// Prints an error for any option not in `known` (ends with {NULL}; --help is known); false if any.
bool cli_check_known(const cli_args *a, const cli_option *known);
/// Parses a number option with the problem file's strict decimal grammar (src/decimal.h:
/// no hex, no inf/nan, no spaces or trailing text, finite). Leaves *out if absent; false,
/// with "dctcal CMD: --key 'value': expected ..." on stderr, if malformed.
bool cli_double(const cli_args *a, const char *key, double *out);
/// cli_double, then the value must lie in [min, max] (unit for the message, may be ""):
/// "dctcal CMD: --key 'value': expected a number in [min, max] unit".
bool cli_double_in(const cli_args *a, const char *key, double min, double max, const char *unit, double *out);
/// The same for a whole number in [min, max]: decimal digits with an optional minus, no
/// '+', no leading zero, no exponent or fraction (the problem file's integer grammar).
bool cli_long(const cli_args *a, const char *key, long long min, long long max, long long *out);
/// cli_long for an unsigned option in [min, max].
bool cli_unsigned(const cli_args *a, const char *key, unsigned min, unsigned max, unsigned *out);
/// The text checks behind cli_double / cli_long, for a part of an option's value
/// (e.g. one side of --grid NxM). s[0..len) is the text (s may go on); no message is printed.
bool cli_text_is_double(const char *s, size_t len, double *out);
bool cli_text_is_long(const char *s, size_t len, long long min, long long max, long long *out);

/// s as one printable line for a message (control characters escaped, long text cut:
/// src/decimal.h dct_text_shown). Every CLI message that echoes a value uses it. The text
/// lives in one of a few static buffers, so use it at most four times per message.
const char *cli_shown(const char *s);

/// The same for a path the run writes (--out, synth's prefix): escaped, never cut, in one of
/// eight static buffers.
const char *cli_path_shown(const char *s);

/// Every value of a repeatable option, in order, in a new array *values (free() it; NULL
/// when there is none) of *count entries. False, with a message, when memory runs out.
bool cli_get_all(const cli_args *a, const char *key, const char ***values, size_t *count);
/// Applies every --effect NAME:key=value,... to fx (and a sensor offset to so, may be NULL).
bool cli_effects(const cli_args *a, dct_effects *fx, dct_sensor_offset *so);

/// Loads and compiles a problem, printing errors; returns the exit code.
int cli_load_problem(const char *path, dct_problem **problem, dct_model **model);

/// --shift-control paper|coordinated into *out (DCT_SHIFT_CONTROL_COUNT, the problem's own
/// shift.control, when absent); false, with a message naming the value, else (exit 2).
bool cli_shift_control(const cli_args *a, dct_shift_control *out);
/// --plant own|foreign into *mode (DCT_PLANT_OWN when absent), refusing --perturb with foreign
/// (src/cli/plant_args.c). With variant_seed non-NULL, also --variant-seed K (0..2^63-1, default
/// 1; only with --plant foreign). False, with a message naming the option, else (exit 2).
bool cli_plant(const cli_args *a, dct_plant_mode *mode, uint64_t *variant_seed);
/// cli_load_problem with --shift-control paper|coordinated applied to the problem's shift
/// section before it is compiled (exit code DCT_EXIT_USAGE for another value).
int cli_load_problem_control(const cli_args *a, const char *path, dct_problem **problem, dct_model **model);

/// Reads the run options shared by commands (--stage --life-km --life-engagements --rise-rate
/// --max-pressure --fidelity --friction --regularisation --friction-law --damping-scale). Returns
/// false (message printed) on bad values.
bool cli_run_options(const cli_args *a, const dct_problem *problem, dct_run_options *opt);
/// --friction-law linear|exponential into *out (left as it is when absent); false, with a message, else.
bool cli_friction_law(const cli_args *a, dct_friction_law *out);
/// --fidelity full|fast into *out (left as it is when absent); false, with a message, else.
bool cli_fidelity(const cli_args *a, dct_fidelity *out);

/// --out DIR usable (dct_outputs_check_dir); else prints why and returns false (exit 2).
bool cli_out_dir_ok(const char *command, const char *dir);

/// What a command line names must exist in the problem: the --stage (may be NULL) and a
/// --rise-rate / --max-pressure (NAN when absent) within the shift's ranges. Prints the
/// fault and returns false (exit 2) before anything runs, so that a run failing later on
/// a value is the problem file's fault (exit 3).
/// "early, metaphase, final": the stages --stage may name (the on-coming clutch's friction's).
void cli_stage_names(const dct_problem *p, char *out, size_t size);

bool cli_options_fit_problem(const char *command, const char *path, const dct_problem *p, const char *stage,
                             double rise_rate_bar_per_s, double max_pressure_bar);

/// The commands of the table in main.c: each one's handler, --help text and options.
int cmd_simulate(const cli_args *a);
extern const char cli_simulate_help[];
extern const cli_option cli_simulate_options[];
int cmd_sweep(const cli_args *a);
extern const char cli_sweep_help[];
extern const cli_option cli_sweep_options[];
int cmd_optimize(const cli_args *a);
extern const char cli_optimize_help[];
extern const cli_option cli_optimize_options[];
int cmd_calibrate(const cli_args *a);
/// What `calibrate` checks before its search (the options, the problem, its label map and torque
/// levels against each other, the reserve pressure) without searching or writing: an exit code,
/// the fault printed. recalibrate runs it on the nominal problem before its minutes of fitting.
int cli_calibrate_check(const cli_args *a);
extern const char cli_calibrate_help[];
extern const cli_option cli_calibrate_options[];
int cmd_compare(const cli_args *a);
extern const char cli_compare_help[];
extern const cli_option cli_compare_options[];
int cmd_synth(const cli_args *a);
extern const char cli_synth_help[];
extern const cli_option cli_synth_options[];
int cmd_diagnose(const cli_args *a);
extern const char cli_diagnose_help[];
extern const cli_option cli_diagnose_options[];
int cmd_identify(const cli_args *a);
extern const char cli_identify_help[];
extern const cli_option cli_identify_options[];
int cmd_recalibrate(const cli_args *a);
extern const char cli_recalibrate_help[];
extern const cli_option cli_recalibrate_options[];
int cmd_blindtest(const cli_args *a);
extern const char cli_blindtest_help[];
extern const cli_option cli_blindtest_options[];

/// Refuses a measured shift given twice (the same file by another path, or a byte-identical
/// copy), with "dctcal CMD: ..." on stderr; files that cannot be read are left to the loader.
bool cli_measured_distinct(const char *cmd, const char *const *paths, size_t n);
/// The fit options diagnose and identify share (--fidelity, --threads 1..8, --fit-evaluations
/// 5..500) on top of dct_diag_def_default(); false (message printed) on a bad value.
struct dct_diag_def;
bool cli_fit_options(const cli_args *a, struct dct_diag_def *def);
/// A fit's progress on stderr, one line per step ("COMMAND: [done/total] step, seconds"): a fit
/// takes seconds to minutes. `p` holds the command and the start time; it must outlive the fit.
typedef struct cli_fit_progress {
    const char *command;
    double start_s;
} cli_fit_progress;
void cli_fit_progress_on(struct dct_diag_def *def, cli_fit_progress *p, const char *command);
/// Loads each measured shift with its sidecar, cuts it to dct_diag_window and refuses one
/// shift given twice in any spelling; *out receives the array (free it with
/// cli_measured_free, also on failure). Returns an exit code.
int cli_measured_load(const char *cmd, const dct_model *model, const char *const *paths, size_t n, bool quiet,
                      dct_measured ***out);
void cli_measured_free(dct_measured **shifts, size_t n);

/// Messages to the user, printf-style: to stderr (errors, progress) and to stdout (results).
/// Every control byte except the message's own line breaks is shown escaped (\xHH, \r, \t),
/// so an echoed value cannot move the cursor or recolour the terminal (docs/cli.md).
DCT_PRINTF(1, 2) void cli_error(const char *fmt, ...);

/// The exit status of a failed dct_outputs_commit: 2 when a result would replace an input of
/// the run (a bad --out), else 1.
int cli_commit_exit(dct_status st);

/// Before a long run: none of the results OUT/NAME a command writes would replace an input of the
/// run (dct_outputs_protect_input). DCT_EXIT_OK, or DCT_EXIT_USAGE with a message.
int cli_results_clear_of_inputs(const char *cmd, const char *out, const char *sub, const char *const *names);

/// What calibrate writes in its folder besides pareto_<stage>.png (NULL-terminated), the store
/// included: recalibrate checks its two calibrations' folders against its inputs before it fits.
extern const char *const cli_calibrate_result_names[];
DCT_PRINTF(1, 2) void cli_say(const char *fmt, ...);

#endif
