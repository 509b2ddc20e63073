// SPDX-License-Identifier: MIT
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "base/decimal.h"
#include "base/mpi_launch.h"
#include "cli/cli.h"
#include "dctcal/outputs.h"

/// The parser's block: every cli_args array of the one command line of this process.
/// Kept until exit (reachable, so no leak report) or the next cli_parse.
static const char **parsed_block = NULL;

static void free_parsed_block(void)
{
    free(parsed_block);
    parsed_block = NULL;
}

const char *cli_shown(const char *s)
{
    enum {
        SHOWN_BYTES = 200,
        RING = 4
    };
    static char ring[RING][4 * SHOWN_BYTES + 8]; // a message echoes at most a few values at once
    static unsigned next = 0;
    char *out = ring[next++ % RING];
    return dct_text_shown(out, sizeof ring[0], s ? s : "", s ? strlen(s) : 0, SHOWN_BYTES);
}

const char *cli_path_shown(const char *s)
{
    enum {
        RING = 8
    };
    static char ring[RING][4 * DCT_PATH_MAX + 8]; // every byte may become \xHH
    static unsigned next = 0;
    char *out = ring[next++ % RING];
    size_t len = s ? strlen(s) : 0;
    return dct_text_shown(out, sizeof ring[0], s ? s : "", len, len < DCT_PATH_MAX ? len : DCT_PATH_MAX);
}

/// Only --effect and --set may be given more than once (docs/cli.md): any other option
/// given twice is a mistake that last-wins would hide.
static bool option_repeats(const char *key)
{
    return strcmp(key, "effect") == 0 || strcmp(key, "set") == 0;
}

static bool check_no_repeats(const cli_args *a)
{
    for (int i = 1; i < a->option_count; ++i) {
        for (int j = 0; j < i; ++j) {
            if (strcmp(a->keys[i], a->keys[j]) == 0 && !option_repeats(a->keys[i])) {
                cli_error("dctcal %s: option --%s given twice: expected it at most once (only --effect and "
                          "--set may repeat)\n",
                          a->command, cli_shown(a->keys[i]));
                return false;
            }
        }
    }
    return true;
}

/// getopt_long's value for options[k]: above every character it may return itself.
enum {
    OPTION_ID_BASE = 256
};

/// getopt_long's table: the command's options, then --help, then the zero row.
static struct option *long_options(const cli_option *options)
{
    size_t n = 0;
    while (options[n].name) {
        ++n;
    }
    struct option *longopts = calloc(n + 2, sizeof *longopts);
    if (!longopts) {
        return NULL;
    }
    for (size_t k = 0; k <= n; ++k) {
        bool help = k == n;
        longopts[k].name = help ? "help" : options[k].name;
        longopts[k].has_arg = !help && options[k].takes_value ? required_argument : no_argument;
        longopts[k].val = OPTION_ID_BASE + (int)k;
    }
    return longopts;
}

/// An option word, argv[i] = "--NAME...", read with getopt_long into out. An exact NAME it
/// knows is taken with its value; anything else (unknown, an abbreviation getopt would
/// accept, --NAME=VALUE) is an unknown option with the next word as its value, as dctcal
/// always read it. Returns the index of the next word, or -1 when a value is missing.
static int read_option(int argc, char **argv, int i, const struct option *longopts, cli_args *out)
{
    const char *key = argv[i] + 2;
    optind = i; // one word at a time: positional words never reach getopt_long
    int id = getopt_long(argc, argv, "+:", longopts, NULL);
    const struct option *o = id >= OPTION_ID_BASE ? &longopts[id - OPTION_ID_BASE] : NULL;
    out->keys[out->option_count] = key;
    if (o && strcmp(o->name, key) == 0) {
        out->values[out->option_count++] = o->has_arg == required_argument ? optarg : NULL;
        return optind;
    }
    if (id == ':' || i + 1 >= argc) {
        cli_error("dctcal %s: option --%s needs a value\n", out->command, cli_shown(key));
        return -1;
    }
    out->values[out->option_count++] = argv[i + 1];
    return i + 2;
}

bool cli_parse(const char *command, int argc, char **argv, const cli_option *options, cli_args *out)
{
    memset(out, 0, sizeof *out);
    out->command = command;
    // argc entries per array bound every count: no cap on positionals or options.
    size_t n = argc > 0 ? (size_t)argc : 1;
    const char **block = calloc(3 * n, sizeof *block);
    struct option *longopts = long_options(options);
    if (!block || !longopts) {
        cli_error("dctcal %s: out of memory reading the command line\n", out->command);
        free(block);
        free(longopts);
        return false;
    }
    if (!parsed_block) {
        atexit(free_parsed_block);
    }
    free(parsed_block);
    parsed_block = block;
    out->positional = block;
    out->keys = block + n;
    out->values = block + 2 * n;
    opterr = 0; // the messages are dctcal's own
    int i = 1;
    while (i > 0 && i < argc) {
        const char *arg = argv[i];
        if (strncmp(arg, "--", 2) != 0 || arg[2] == '\0') {
            out->positional[out->positional_count++] = arg;
            ++i;
        } else {
            i = read_option(argc, argv, i, longopts, out);
        }
    }
    free(longopts);
    return i > 0 && check_no_repeats(out);
}

/// The command line's own checks: the exit code, with *run set when the command is to run
/// (*a filled); --help is done here.
static int dispatch_checks(const cli_command *cmd, int argc, char **argv, cli_args *a, bool *run)
{
    *run = false;
    if (!cmd->options) { // a command without options takes no argument but --help
        if (argc == 2 && strcmp(argv[1], "--help") == 0) {
            printf("usage: dctcal %s\n\n%s\n", cmd->synopsis, cmd->summary);
            return DCT_EXIT_OK;
        }
        if (argc > 1) {
            cli_error("dctcal %s: unexpected argument '%s' (it takes none but --help)\n", argv[0], cli_shown(argv[1]));
            return DCT_EXIT_USAGE;
        }
        *a = (cli_args){.command = argv[0]};
        *run = true;
        return DCT_EXIT_OK;
    }
    if (!cli_parse(cmd->name, argc, argv, cmd->options, a)) return DCT_EXIT_USAGE;
    if (cli_flag(a, "help")) {
        fputs(cmd->help, stdout);
        return DCT_EXIT_OK;
    }
    if (!cli_check_known(a, cmd->options)) return DCT_EXIT_USAGE;
    bool too_few = a->positional_count < cmd->min_positional;
    bool too_many = cmd->max_positional >= 0 && a->positional_count > cmd->max_positional;
    if (too_few || too_many || (cmd->needs_out && !cli_get(a, "out"))) {
        fputs(cmd->help, stderr);
        return DCT_EXIT_USAGE;
    }
    *run = true;
    return DCT_EXIT_OK;
}

int cli_dispatch(const cli_command *cmd, int argc, char **argv)
{
    // Under mpirun every rank parses the same line: only rank 0 says what is wrong (or --help).
    int saved[2] = {-1, -1};
    if (dct_launched_rank() > 0) {
        fflush(stdout);
        fflush(stderr);
        int null_fd = open("/dev/null", O_WRONLY | O_CLOEXEC);
        for (int k = 0; k < 2 && null_fd >= 0; ++k) {
            saved[k] = dup(k + 1);
            if (saved[k] >= 0) dup2(null_fd, k + 1);
        }
        if (null_fd >= 0) close(null_fd);
    }
    cli_args a;
    bool run = false;
    int rc = dispatch_checks(cmd, argc, argv, &a, &run);
    fflush(stdout);
    fflush(stderr);
    for (int k = 0; k < 2; ++k) {
        if (saved[k] < 0) continue;
        dup2(saved[k], k + 1);
        close(saved[k]);
    }
    return run ? cmd->run(&a) : rc;
}

const char *cli_get(const cli_args *a, const char *key)
{
    const char *v = NULL;
    for (int i = 0; i < a->option_count; ++i) {
        if (strcmp(a->keys[i], key) == 0) {
            v = a->values[i];
        }
    }
    return v;
}

bool cli_flag(const cli_args *a, const char *key)
{
    for (int i = 0; i < a->option_count; ++i) {
        if (strcmp(a->keys[i], key) == 0) {
            return true;
        }
    }
    return false;
}

bool cli_check_known(const cli_args *a, const cli_option *known)
{
    bool ok = true;
    for (int i = 0; i < a->option_count; ++i) {
        bool found = strcmp(a->keys[i], "help") == 0;
        for (const cli_option *k = known; k->name; ++k) {
            found = found || strcmp(k->name, a->keys[i]) == 0;
        }
        if (!found) {
            cli_error("dctcal %s: unknown option --%s (see dctcal %s --help)\n", a->command, cli_shown(a->keys[i]),
                      a->command);
            ok = false;
        }
    }
    return ok;
}

bool cli_text_is_double(const char *s, size_t len, double *out)
{
    // The grammar first: strtod alone would take hex, inf, nan and leading spaces.
    if (!dct_decimal_syntax_ok(s, len)) {
        return false;
    }
    char *text = malloc(len + 1); // strtod needs the text alone, s may go on
    if (!text) {
        return false;
    }
    memcpy(text, s, len);
    text[len] = '\0';
    char *end = NULL;
    double x = strtod(text, &end);
    // A nonzero literal that underflows to 0 (5e-400) is refused, not read as 0.
    bool ok = end == text + len && isfinite(x) && !(x == 0.0 && dct_decimal_names_nonzero(s, len));
    free(text);
    if (ok) {
        *out = x == 0.0 ? 0.0 : x; // -0 is read as 0: it would print as -0
    }
    return ok;
}

bool cli_text_is_long(const char *s, size_t len, long long min, long long max, long long *out)
{
    size_t i = len > 0 && s[0] == '-' ? 1 : 0; // no '+': decimal digits with an optional minus
    size_t first = i;
    while (i < len && s[i] >= '0' && s[i] <= '9') {
        ++i;
    }
    // As in the problem file: digits only, and no leading zero (YAML would read 010 as octal).
    if (i != len || i == first || (s[first] == '0' && len - first > 1)) {
        return false;
    }
    char text[32]; // strtoll needs the text alone; a longer one is out of range anyway
    if (len >= sizeof text) {
        return false;
    }
    memcpy(text, s, len);
    text[len] = '\0';
    errno = 0;
    char *end = NULL;
    long long v = strtoll(text, &end, 10);
    if (end != text + len || errno == ERANGE || v < min || v > max) {
        return false;
    }
    *out = v;
    return true;
}

bool cli_double(const cli_args *a, const char *key, double *out)
{
    const char *v = cli_get(a, key);
    if (!v) {
        return true;
    }
    if (!cli_text_is_double(v, strlen(v), out)) {
        fprintf(stderr,
                "dctcal %s: --%s '%s': expected a finite decimal number (like 12, -0.5 or 2.5e-3; not one that "
                "underflows to 0)\n",
                a->command, key, cli_shown(v));
        return false;
    }
    return true;
}

bool cli_double_in(const cli_args *a, const char *key, double min, double max, const char *unit, double *out)
{
    double x = *out;
    if (!cli_double(a, key, &x)) {
        return false;
    }
    const char *v = cli_get(a, key);
    if (v && !(x >= min && x <= max)) {
        cli_error("dctcal %s: --%s '%s': expected a number in [%g, %g]%s%s (docs/cli.md)\n", a->command, key,
                  cli_shown(v), min, max, unit[0] ? " " : "", unit);
        return false;
    }
    *out = x;
    return true;
}

bool cli_long(const cli_args *a, const char *key, long long min, long long max, long long *out)
{
    const char *v = cli_get(a, key);
    if (!v) {
        return true;
    }
    if (!cli_text_is_long(v, strlen(v), min, max, out)) {
        cli_error("dctcal %s: --%s '%s': expected a whole number in %lld..%lld (decimal digits only)\n", a->command,
                  key, cli_shown(v), min, max);
        return false;
    }
    return true;
}

bool cli_unsigned(const cli_args *a, const char *key, unsigned min, unsigned max, unsigned *out)
{
    long long v = *out;
    if (!cli_long(a, key, min, max, &v)) {
        return false;
    }
    *out = (unsigned)v;
    return true;
}

/// Loads and compiles a problem; `control` (DCT_SHIFT_CONTROL_COUNT = the file's) replaces
/// the shift section's control mode before the compile.
static int load_problem(const char *path, dct_shift_control control, dct_problem **problem, dct_model **model)
{
    dct_problem_error err;
    dct_outputs_protect_input(path); // no result may replace the problem file
    dct_status st = dct_problem_load(path, problem, &err);
    if (st != DCT_OK) {
        cli_error("dctcal: %s\n", err.message);
        return DCT_EXIT_INPUT;
    }
    if ((*problem)->shift && control != DCT_SHIFT_CONTROL_COUNT) {
        (*problem)->shift->control = control;
    }
    char msg[512];
    *model = dct_model_create(*problem, msg, sizeof msg);
    if (!*model) {
        bool names_file = strncmp(msg, path, strlen(path)) == 0; // a key message names it already
        cli_error("dctcal: %s%s%s\n", names_file ? "" : path, names_file ? "" : ": ", msg);
        dct_problem_free(*problem);
        *problem = NULL;
        return DCT_EXIT_INPUT;
    }
    return DCT_EXIT_OK;
}

int cli_load_problem(const char *path, dct_problem **problem, dct_model **model)
{
    return load_problem(path, DCT_SHIFT_CONTROL_COUNT, problem, model);
}

bool cli_shift_control(const cli_args *a, dct_shift_control *out)
{
    const char *mode = cli_get(a, "shift-control");
    *out = DCT_SHIFT_CONTROL_COUNT;
    if (!mode) {
        return true;
    }
    if (strcmp(mode, "paper") == 0) {
        *out = DCT_SHIFT_CONTROL_PAPER;
    } else if (strcmp(mode, "coordinated") == 0) {
        *out = DCT_SHIFT_CONTROL_COORDINATED;
    } else {
        cli_error("dctcal %s: --shift-control '%s': expected paper or coordinated\n", a->command, cli_shown(mode));
        return false;
    }
    return true;
}

int cli_load_problem_control(const cli_args *a, const char *path, dct_problem **problem, dct_model **model)
{
    dct_shift_control control;
    if (!cli_shift_control(a, &control)) {
        return DCT_EXIT_USAGE;
    }
    int rc = load_problem(path, control, problem, model);
    if (rc == DCT_EXIT_OK && control != DCT_SHIFT_CONTROL_COUNT && (*problem)->shift == NULL) {
        // A mode for a shift that is not there would be ignored in silence.
        cli_error("dctcal %s: --shift-control: the problem has no shift (%s has no shift section)\n", a->command,
                  cli_shown(path));
        dct_model_destroy(*model);
        dct_problem_free(*problem);
        *model = NULL;
        *problem = NULL;
        return DCT_EXIT_USAGE;
    }
    return rc;
}

bool cli_run_options(const cli_args *a, const dct_problem *problem, dct_run_options *opt)
{
    *opt = dct_run_options_default();
    opt->stage = cli_get(a, "stage");
    if (!cli_double_in(a, "life-km", 0.0, CLI_MAX_LIFE_KM, "km", &opt->life_km) ||
        !cli_double_in(a, "rise-rate", CLI_MIN_CONTROL, CLI_MAX_RISE_RATE, "bar/s", &opt->rise_rate_bar_per_s) ||
        !cli_double_in(a, "max-pressure", CLI_MIN_CONTROL, CLI_MAX_PRESSURE, "bar", &opt->max_pressure_bar)) {
        return false;
    }
    double engagements = NAN;
    if (!cli_double_in(a, "life-engagements", 0.0, CLI_MAX_LIFE_KM * problem->metrics.engagements_per_km, "engagements",
                       &engagements)) {
        return false;
    }
    if (!isnan(engagements)) {
        if (!isnan(opt->life_km)) {
            cli_error("dctcal %s: give --life-km or --life-engagements, not both\n", a->command);
            return false;
        }
        opt->life_km = engagements / problem->metrics.engagements_per_km;
    }
    if (!isnan(opt->life_km) && opt->stage) {
        cli_error("dctcal %s: give --stage or a life position, not both\n", a->command);
        return false;
    }
    if (!cli_fidelity(a, &opt->fidelity)) {
        return false;
    }
    const char *fr = cli_get(a, "friction");
    if (fr) {
        if (strcmp(fr, "events") == 0) {
            opt->friction_mode = DCT_FRICTION_EVENTS;
        } else if (strcmp(fr, "regularised") == 0) {
            opt->friction_mode = DCT_FRICTION_REGULARISED;
        } else {
            cli_error("dctcal %s: --friction '%s': expected events or regularised\n", a->command, cli_shown(fr));
            return false;
        }
    }
    if (!cli_double_in(a, "regularisation", CLI_MIN_REGULARISATION, CLI_MAX_REGULARISATION, "rad/s",
                       &opt->regularisation_radps))
        return false;
    if (cli_get(a, "regularisation") && opt->friction_mode != DCT_FRICTION_REGULARISED) {
        // It shapes only the regularised law: without it the value would be ignored unsaid.
        cli_error("dctcal %s: --regularisation: only with --friction regularised\n", a->command);
        return false;
    }
    return cli_friction_law(a, &opt->friction_law) &&
           cli_double_in(a, "damping-scale", CLI_MIN_DAMPING_SCALE, CLI_MAX_DAMPING_SCALE, "", &opt->damping_scale);
}

bool cli_friction_law(const cli_args *a, dct_friction_law *out)
{
    const char *law = cli_get(a, "friction-law");
    if (!law) {
        return true;
    }
    if (strcmp(law, "linear") == 0) {
        *out = DCT_FRICTION_LINEAR;
    } else if (strcmp(law, "exponential") == 0) {
        *out = DCT_FRICTION_EXPONENTIAL;
    } else {
        fprintf(stderr, "dctcal %s: --friction-law '%s': expected linear or exponential\n", a->command, cli_shown(law));
        return false;
    }
    return true;
}

bool cli_fidelity(const cli_args *a, dct_fidelity *out)
{
    const char *fid = cli_get(a, "fidelity");
    if (!fid) {
        return true;
    }
    if (strcmp(fid, "full") != 0 && strcmp(fid, "fast") != 0) {
        cli_error("dctcal %s: --fidelity '%s': expected full or fast\n", a->command, cli_shown(fid));
        return false;
    }
    *out = strcmp(fid, "full") == 0 ? DCT_FIDELITY_FULL : DCT_FIDELITY_FAST;
    return true;
}

bool cli_get_all(const cli_args *a, const char *key, const char ***values, size_t *count)
{
    size_t n = 0;
    for (int i = 0; i < a->option_count; ++i) {
        n += strcmp(a->keys[i], key) == 0;
    }
    *values = NULL;
    *count = 0;
    if (n == 0) {
        return true;
    }
    const char **v = malloc(n * sizeof *v);
    if (!v) {
        cli_error("dctcal %s: out of memory reading --%s\n", a->command, key);
        return false;
    }
    for (int i = 0; i < a->option_count; ++i) {
        if (strcmp(a->keys[i], key) == 0) {
            v[(*count)++] = a->values[i];
        }
    }
    *values = v;
    return true;
}

bool cli_effects(const cli_args *a, dct_effects *fx, dct_sensor_offset *so)
{
    const char **specs = NULL;
    size_t n = 0;
    if (!cli_get_all(a, "effect", &specs, &n)) {
        return false;
    }
    bool ok = true;
    for (size_t i = 0; i < n && ok; ++i) {
        char err[256];
        if (dct_effects_apply_spec(specs[i], fx, so, err, sizeof err) != DCT_OK) {
            cli_error("dctcal %s: --effect %s: %s\n", a->command, cli_shown(specs[i]), cli_shown(err));
            ok = false;
        }
    }
    free(specs);
    return ok;
}
