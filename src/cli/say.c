// SPDX-License-Identifier: MIT
/// What the tool says to its user (cli.h): every message goes out through here, so that no
/// control byte from an echoed value (a path, an argument, a text from an input file) reaches
/// the terminal as an escape sequence (docs/cli.md "Echoed values").
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "base/utf8.h"
#include "cli/cli.h"
#include "dctcal/fsutil.h"
#include "dctcal/outputs.h"

/// Writes text with every control byte but the message's own line breaks, and every byte of
/// no valid UTF-8 sequence, shown as an escape (a backstop: echoed values pass cli_shown).
static void put_shown(FILE *f, const char *text)
{
    for (const unsigned char *p = (const unsigned char *)text; *p; ++p) {
        size_t seq = *p >= 0x80 ? dct_utf8_sequence(p) : 1; // text ends in a NUL: bounded
        if (seq > 1) {
            fwrite(p, 1, seq, f);
            p += seq - 1;
        } else if (*p == '\n' || (*p >= 0x20 && *p != 0x7f && seq == 1)) {
            fputc(*p, f);
        } else if (*p == '\r') {
            fputs("\\r", f);
        } else if (*p == '\t') {
            fputs("\\t", f);
        } else {
            fprintf(f, "\\x%02x", *p);
        }
    }
}

static void say(FILE *f, const char *fmt, va_list ap)
{
    char small[1024];
    va_list copy;
    va_copy(copy, ap);
    int n = vsnprintf(small, sizeof small, fmt, copy);
    va_end(copy);
    if (n < 0) {
        return;
    }
    if ((size_t)n < sizeof small) {
        put_shown(f, small);
        return;
    }
    char *big = malloc((size_t)n + 1);
    if (big == NULL) {
        put_shown(f, small); // cut, but said
        return;
    }
    vsnprintf(big, (size_t)n + 1, fmt, ap);
    put_shown(f, big);
    free(big);
}

void cli_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    say(stderr, fmt, ap);
    va_end(ap);
}

void cli_say(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    say(stdout, fmt, ap);
    va_end(ap);
}

int cli_commit_exit(dct_status st)
{
    return st == DCT_ERR_USAGE ? DCT_EXIT_USAGE : DCT_EXIT_FAILURE;
}

int cli_results_clear_of_inputs(const char *cmd, const char *out, const char *sub, const char *const *names)
{
    char folder[DCT_PATH_MAX];
    if (sub && !dct_path_fits(dct_path_join(folder, sizeof folder, out, sub))) return DCT_EXIT_OK; // --out was checked
    for (size_t i = 0; names[i]; ++i) {
        char path[DCT_PATH_MAX], err[2 * DCT_PATH_MAX + 128];
        if (!dct_path_fits(dct_path_join(path, sizeof path, sub ? folder : out, names[i]))) continue;
        if (dct_outputs_replaces_input(path, err, sizeof err)) {
            cli_error("dctcal %s: %s\n", cmd, err);
            return DCT_EXIT_USAGE;
        }
    }
    return DCT_EXIT_OK;
}
