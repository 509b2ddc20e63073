// SPDX-License-Identifier: MIT
/// gnuplot pictures. gnuplot reads the CSV itself (columns by header name), so no
/// data pass through this process; only a short script is piped to it.
#include "dctcal/plot.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

dct_status dct_plot_run_script(const char *script, const char *out_path, char *err, size_t err_size)
{
    char temp[4200];
    snprintf(temp, sizeof temp, "%s.tmpXXXXXX", out_path);
    int fd = mkstemp(temp);
    if (fd < 0) {
        snprintf(err, err_size, "cannot create a temporary file beside '%s'", out_path);
        return DCT_ERR_IO;
    }
    close(fd);
    // Substitute every @OUT@ with the temporary name.
    size_t need = strlen(script) + 1;
    for (const char *q = strstr(script, "@OUT@"); q; q = strstr(q + 5, "@OUT@")) {
        need += strlen(temp);
    }
    char *text = malloc(need);
    if (!text) {
        unlink(temp);
        snprintf(err, err_size, "out of memory");
        return DCT_ERR_NOMEM;
    }
    char *w = text;
    for (const char *r = script; *r;) {
        if (strncmp(r, "@OUT@", 5) == 0) {
            w += sprintf(w, "%s", temp);
            r += 5;
        } else {
            *w++ = *r++;
        }
    }
    *w = '\0';
    FILE *gp = popen("gnuplot 2>&1", "w");
    if (!gp) {
        free(text);
        unlink(temp);
        snprintf(err, err_size, "cannot start gnuplot (install the Debian package gnuplot-nox)");
        return DCT_ERR_IO;
    }
    fputs(text, gp);
    free(text);
    int rc = pclose(gp);
    if (rc != 0 || !WIFEXITED(rc) || WEXITSTATUS(rc) != 0) {
        unlink(temp);
        snprintf(err, err_size, "gnuplot failed (exit status %d) drawing '%s'; is gnuplot-nox installed?",
                 WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, out_path);
        return DCT_ERR_IO;
    }
    if (rename(temp, out_path) != 0) {
        unlink(temp);
        snprintf(err, err_size, "cannot rename the picture to '%s'", out_path);
        return DCT_ERR_IO;
    }
    return DCT_OK;
}

/// Appends to buf (bounded).
static void append(char *buf, size_t size, const char *fmt, const char *a, const char *b)
{
    size_t n = strlen(buf);
    if (n < size) {
        snprintf(buf + n, size - n, fmt, a, b);
    }
}

dct_status dct_plot_shift(const dct_model *m, const char *csv_path, const char *png_path, const char *title,
                          char *err, size_t err_size)
{
    static const char *colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"};
    char script[16384];
    snprintf(script, sizeof script,
             "set terminal pngcairo noenhanced size 1100,800 font 'sans,10'\n"
             "set output '@OUT@'\n"
             "set datafile separator ','\n"
             "set key autotitle columnhead outside right\n"
             "set grid\n"
             "set multiplot layout 2,1 title '%s'\n"
             "set ylabel 'speed (rpm)'\n"
             "plot ",
             title);
    // Speeds of every body a clutch touches (drum and hubs in the DCT), without repeats.
    int seen[64] = {0};
    int k = 0;
    for (int c = 0; c < m->clutch_count; ++c) {
        int ends[2] = {m->clutches[c].a, m->clutches[c].b};
        for (int e = 0; e < 2; ++e) {
            int b = ends[e];
            if (b < 64 && seen[b]) {
                continue;
            }
            if (b < 64) seen[b] = 1;
            char col[128];
            snprintf(col, sizeof col, "%s_speed_rpm", m->bodies[b].name);
            char item[400];
            snprintf(item, sizeof item, "%s'%s' using 'time_s':'%s' with lines lw 1.5 lc rgb '%s' title '%s'",
                     k ? ", " : "", csv_path, col, colors[k % 8], m->bodies[b].name);
            append(script, sizeof script, "%s%s", item, "");
            ++k;
        }
    }
    append(script, sizeof script, "%s%s", "\nset xlabel 'time (s)'\nset ylabel 'clutch torque (N m)'\nplot ", "");
    for (int c = 0; c < m->clutch_count; ++c) {
        char item[400];
        snprintf(item, sizeof item, "%s'%s' using 'time_s':'%s_torque_nm' with lines lw 1.5 lc rgb '%s' title '%s clutch'",
                 c ? ", " : "", csv_path, m->clutches[c].name, colors[c % 8], m->clutches[c].name);
        append(script, sizeof script, "%s%s", item, "");
    }
    if (m->engine_body >= 0) {
        char item[400];
        snprintf(item, sizeof item, ", '%s' using 'time_s':'engine_torque_nm' with lines lw 1 dt 2 lc rgb '#555555' title 'engine'",
                 csv_path);
        append(script, sizeof script, "%s%s", item, "");
    }
    append(script, sizeof script, "%s%s", "\nunset multiplot\n", "");
    return dct_plot_run_script(script, png_path, err, err_size);
}
