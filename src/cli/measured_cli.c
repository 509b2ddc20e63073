// SPDX-License-Identifier: MIT
/// Measured shifts for the commands that read them (diagnose, identify): each given once, each
/// loaded with its sidecar and cut to the shift window (docs/diagnose.md).
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "base/clock.h"
#include "cli/cli.h"
#include "dctcal/diagnose.h"
#include "dctcal/measured.h"
#include "dctcal/outputs.h"

/// True when the files at a and b hold the same bytes (sizes already equal).
static bool same_content(const char *a, const char *b)
{
    FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
    bool same = fa && fb;
    char ba[65536], bb[65536];
    while (same) {
        size_t na = fread(ba, 1, sizeof ba, fa), nb = fread(bb, 1, sizeof bb, fb);
        same = na == nb && memcmp(ba, bb, na) == 0;
        if (na < sizeof ba) break;
    }
    if (fa) fclose(fa);
    if (fb) fclose(fb);
    return same;
}

/// Refuses a measured shift given twice: the same file by another path (./a.csv, a
/// symlink, a hard link: same device and inode) or a byte-identical copy. A file that
/// cannot be read is left to the loader, which names it.
bool cli_measured_distinct(const char *cmd, const char *const *paths, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        struct stat si;
        if (stat(paths[i], &si) != 0) continue;
        for (size_t j = i + 1; j < n; ++j) {
            struct stat sj;
            if (stat(paths[j], &sj) != 0) continue;
            const char *why = NULL;
            if (si.st_dev == sj.st_dev && si.st_ino == sj.st_ino)
                why = "are the same file";
            else if (si.st_size == sj.st_size && same_content(paths[i], paths[j]))
                why = "are byte-identical copies";
            if (why) {
                cli_error("dctcal %s: '%s' and '%s' %s: expected each measured shift once (a shift "
                          "given twice would be scored as its own held-out shift)\n",
                          cmd, paths[i], paths[j], why);
                return false;
            }
        }
    }
    return true;
}

/// Refuses a measured shift given twice in any spelling of its files (after check_duplicates'
/// cheap file checks): the loaded shift windows, the samples the diagnosis replays, are
/// compared with dct_measured_same_shift (docs/diagnose.md).
static bool check_same_shifts(const char *cmd, dct_measured *const *shifts, size_t n)
{
    bool ignore_stage = strcmp(cmd, "identify") == 0;
    char how[2048];
    for (size_t i = 0; i < n; ++i) {
        for (size_t j = i + 1; j < n; ++j) {
            // identify never uses the stage: a copy with another (or no) stage is the same shift.
            char *si = shifts[i]->stage, *sj = shifts[j]->stage;
            if (ignore_stage) shifts[i]->stage = shifts[j]->stage = NULL;
            bool same = dct_measured_same_shift(shifts[i], shifts[j], how, sizeof how);
            shifts[i]->stage = si;
            shifts[j]->stage = sj;
            if (same) {
                cli_error("dctcal %s: '%s' and '%s' hold the same shift (%s, every channel within the "
                          "written precision, %srise rate and max pressure): expected each measured "
                          "shift once (a shift given twice would be scored as its own held-out shift)\n",
                          cmd, shifts[i]->source_path, shifts[j]->source_path, how,
                          ignore_stage ? "" : "the same stage or one not given, ");
                return false;
            }
        }
    }
    return true;
}

/// Replaces *m by its shift window (dct_diag_window) when that is shorter; returns an exit code.
static int cut_to_window(const char *cmd, const dct_model *model, dct_measured **m, bool quiet)
{
    double from = 0.0, to = 0.0;
    dct_diag_window(model, *m, &from, &to);
    const double t0 = (*m)->time_s[0], t1 = (*m)->time_s[(*m)->sample_count - 1];
    if (from <= t0 && to >= t1) return DCT_EXIT_OK;
    dct_measured *w = NULL;
    dct_status st = dct_measured_window(*m, from, to, &w);
    if (st != DCT_OK) {
        cli_error("dctcal %s: %s: the shift window [%.6g, %.6g] s %s\n", cmd, (*m)->source_path, from, to,
                  st == DCT_ERR_NOMEM ? "does not fit in memory" : "holds fewer than 20 samples: expected at least 20");
        return st == DCT_ERR_NOMEM ? DCT_EXIT_FAILURE : DCT_EXIT_INPUT;
    }
    if (!quiet) {
        cli_error("dctcal %s: %s: replaying its shift window [%.6g, %.6g] s of the recorded [%.6g, %.6g] s "
                  "(docs/diagnose.md)\n",
                  cmd, (*m)->source_path, w->time_s[0], w->time_s[w->sample_count - 1], t0, t1);
    }
    dct_measured_free(*m);
    *m = w;
    return DCT_EXIT_OK;
}

bool cli_fit_options(const cli_args *a, dct_diag_def *def)
{
    *def = dct_diag_def_default();
    return cli_fidelity(a, &def->fidelity) && cli_unsigned(a, "threads", 1, 8, &def->threads) &&
           cli_unsigned(a, "fit-evaluations", 5, 500, &def->fit_evaluations);
}

static void fit_progress(void *user, const char *what, unsigned done, unsigned total)
{
    const cli_fit_progress *p = user;
    cli_error("%s: [%u/%u] %s, %.1f s\n", p->command, done, total, what, dct_monotonic_s() - p->start_s);
}

void cli_fit_progress_on(struct dct_diag_def *def, cli_fit_progress *p, const char *command)
{
    p->command = command;
    p->start_s = dct_monotonic_s();
    def->progress = fit_progress;
    def->progress_user = p;
}

int cli_measured_load(const char *cmd, const dct_model *model, const char *const *paths, size_t n, bool quiet,
                      dct_measured ***out)
{
    dct_measured **shifts = calloc(n ? n : 1, sizeof *shifts); // as many as given
    *out = shifts;
    if (!shifts) return DCT_EXIT_FAILURE;
    char err[1024];
    int rc = DCT_EXIT_OK;
    for (size_t i = 0; i < n && rc == DCT_EXIT_OK; ++i) {
        dct_outputs_protect_input(paths[i]); // and its sidecar, below: no result may replace them
        if (dct_measured_load(paths[i], &shifts[i], err, sizeof err) != DCT_OK) {
            cli_error("dctcal %s: %s\n", cmd, err);
            rc = DCT_EXIT_INPUT;
        } else {
            dct_outputs_protect_input(shifts[i]->sidecar_path);
            rc = cut_to_window(cmd, model, &shifts[i], quiet);
        }
    }
    if (rc == DCT_EXIT_OK && !check_same_shifts(cmd, shifts, n)) rc = DCT_EXIT_USAGE;
    return rc;
}

void cli_measured_free(dct_measured **shifts, size_t n)
{
    for (size_t i = 0; shifts && i < n; ++i) dct_measured_free(shifts[i]);
    free(shifts);
}
