// SPDX-License-Identifier: MIT
/// gnuplot pictures (dctcal/plot.h). gnuplot reads the data files itself; this process
/// only writes a script, whose input-derived text lives in a datablock.
#define _DEFAULT_SOURCE // setpgid, prctl
#include "dctcal/plot.h"

#include <errno.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include "base/grow.h"
#include "dctcal/fsutil.h"
#include "dctcal/interrupt.h"
#include "dctcal/trace.h"

enum {
    PLOT_MAX_LABELS = 256
};

typedef struct text_buf {
    char *s;
    size_t len, cap;
} text_buf;

struct dct_plot {
    text_buf labels; ///< datablock lines, each "L" + text
    text_buf body;   ///< the commands
    int width, height;
    int label_count;
    bool failed; ///< out of memory or too many labels
    char refs[PLOT_MAX_LABELS][24];
};

static void buf_vappend(text_buf *b, bool *failed, const char *fmt, va_list ap)
{
    va_list copy;
    va_copy(copy, ap);
    int n = vsnprintf(NULL, 0, fmt, copy);
    va_end(copy);
    if (n < 0) {
        *failed = true;
        return;
    }
    char *s = dct_grow(b->s, &b->cap, b->len + (size_t)n + 1, 1, 256);
    if (!s) {
        *failed = true;
        return;
    }
    b->s = s;
    vsnprintf(b->s + b->len, b->cap - b->len, fmt, ap);
    b->len += (size_t)n;
}

static void buf_append(text_buf *b, bool *failed, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    buf_vappend(b, failed, fmt, ap);
    va_end(ap);
}

dct_plot *dct_plot_create(int width, int height)
{
    dct_plot *p = calloc(1, sizeof *p);
    if (p) {
        p->width = width;
        p->height = height;
    }
    return p;
}

void dct_plot_destroy(dct_plot *p)
{
    if (p) {
        free(p->labels.s);
        free(p->body.s);
        free(p);
    }
}

void dct_plot_cmd(dct_plot *p, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    buf_vappend(&p->body, &p->failed, fmt, ap);
    va_end(ap);
}

const char *dct_plot_commands(const dct_plot *p)
{
    return p->body.s ? p->body.s : "";
}

const char *dct_plot_label(dct_plot *p, const char *text)
{
    if (p->label_count >= PLOT_MAX_LABELS) {
        p->failed = true;
        return "''";
    }
    char *line = strdup(text ? text : "");
    if (!line) {
        p->failed = true;
        return "''";
    }
    // One datablock line per label: a newline or any other control character would end it.
    for (char *c = line; *c; ++c) {
        if ((unsigned char)*c < 0x20 || *c == 0x7f) {
            *c = ' ';
        }
    }
    // The "L" keeps every line different from the terminator "EOD".
    buf_append(&p->labels, &p->failed, "L%s\n", line);
    free(line);
    int k = ++p->label_count;
    snprintf(p->refs[k - 1], sizeof p->refs[k - 1], "$L[%d][2:]", k);
    return p->refs[k - 1];
}

bool dct_plot_plain_name(const char *name)
{
    if (!name[0] || name[0] == '.') {
        return false;
    }
    for (const char *c = name; *c; ++c) {
        if (!(*c >= 'a' && *c <= 'z') && !(*c >= 'A' && *c <= 'Z') && !(*c >= '0' && *c <= '9') && *c != '_' &&
            *c != '-' && *c != '.') {
            return false;
        }
    }
    return true;
}

/// The whole script: labels, terminal, output (a fixed plain name), body.
static FILE *script_file(const dct_plot *p, const char *temp_png)
{
    FILE *f = tmpfile(); // already unlinked: nothing to leave behind
    if (!f) {
        return NULL;
    }
    if (p->label_count) {
        fprintf(f,
                "$L << EOD\n%s"
                "EOD\n",
                p->labels.s);
    }
    fprintf(f, "set terminal pngcairo noenhanced size %d,%d font 'sans,10'\nset output '%s'\n%s\nunset output\n",
            p->width, p->height, temp_png, p->body.s ? p->body.s : "");
    if (fflush(f) != 0 || ferror(f) || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        return NULL;
    }
    return f;
}

/// The child: dies with dctcal, runs in dir, reads the script on stdin. Only system calls
/// between fork and exec (the parent has threads).
static void exec_gnuplot(pid_t parent, const char *dir, int script_fd, int log_fd)
{
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) {
        _exit(125); // the parent died before prctl
    }
    // Its own process group: a Ctrl-C reaches dctcal alone, whose watcher then kills this
    // child; dctcal blocks its stop signals (interrupt.h), gnuplot must not.
    setpgid(0, 0);
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, NULL);
    if (chdir(dir) != 0 || dup2(script_fd, STDIN_FILENO) < 0 || dup2(log_fd, STDOUT_FILENO) < 0 ||
        dup2(log_fd, STDERR_FILENO) < 0) {
        _exit(126);
    }
    execlp("gnuplot", "gnuplot", (char *)NULL);
    _exit(127);
}

/// Waits for the child without reaping it first, so that the interrupt watcher never
/// kills a reused pid (dctcal/interrupt.h). Returns its wait status, -1 on failure.
static int wait_child(pid_t pid)
{
    siginfo_t info;
    while (waitid(P_PID, (id_t)pid, &info, WEXITED | WNOWAIT) != 0 && errno == EINTR) {
    }
    dct_interrupt_children_lock();
    dct_interrupt_set_child(0);
    int status = -1;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    dct_interrupt_children_unlock();
    return status;
}

/// gnuplot's first complaint (the line after its "line N:" context), for the message.
static void first_complaint(FILE *log, char *out, size_t out_size)
{
    out[0] = '\0';
    char line[512];
    rewind(log);
    while (fgets(line, sizeof line, log)) {
        line[strcspn(line, "\n")] = '\0';
        if (strstr(line, "line ") && (strstr(line, "error") || strchr(line, ':'))) {
            snprintf(out, out_size, ": %.300s", line);
            return;
        }
    }
}

dct_status dct_plot_run(dct_plot *p, const char *dir, const char *png_name, char *err, size_t err_size)
{
    if (p->failed) {
        snprintf(err, err_size, "cannot build the gnuplot script for '%s' (out of memory or over %d labels)", png_name,
                 PLOT_MAX_LABELS);
        return DCT_ERR_NOMEM;
    }
    if (strchr(png_name, '/') || !png_name[0]) {
        snprintf(err, err_size, "internal error: picture name '%s' is not a plain name", png_name);
        return DCT_ERR_IO;
    }
    char temp_path[4200], png_path[4200];
    int tn = snprintf(temp_path, sizeof temp_path, "%s/.dctcal-plot-XXXXXXXX", dir);
    int pn = snprintf(png_path, sizeof png_path, "%s/%s", dir, png_name);
    if (tn < 0 || pn < 0 || (size_t)tn >= sizeof temp_path || (size_t)pn >= sizeof png_path) {
        snprintf(err, err_size, "cannot draw '%s' in '%.200s...': the path is too long", png_name, dir);
        return DCT_ERR_IO;
    }
    // The picture's file is made here, not by gnuplot: O_EXCL (no link followed) and the
    // mode of every other output (dct_create_exclusive); gnuplot truncates it, keeping
    // the mode, and the rename keeps it too.
    int png_fd = dct_create_exclusive(temp_path, 8);
    if (png_fd < 0) {
        snprintf(err, err_size, "cannot create a picture in '%.3000s' (%s)", dir, strerror(errno));
        return DCT_ERR_IO;
    }
    close(png_fd);
    const char *temp_png = strrchr(temp_path, '/') + 1;
    FILE *script = script_file(p, temp_png);
    FILE *log = tmpfile();
    if (!script || !log) {
        if (script) fclose(script);
        if (log) fclose(log);
        snprintf(err, err_size, "cannot create the temporary files to run gnuplot for '%s'", png_path);
        unlink(temp_path);
        return DCT_ERR_IO;
    }
    fflush(stdout);
    fflush(stderr);
    pid_t parent = getpid();
    dct_interrupt_children_lock();
    pid_t pid = fork();
    if (pid == 0) {
        exec_gnuplot(parent, dir, fileno(script), fileno(log));
    }
    dct_interrupt_set_child(pid > 0 ? pid : 0);
    dct_interrupt_children_unlock();
    int status = pid > 0 ? wait_child(pid) : -1;
    fclose(script);
    int code = status != -1 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    dct_status st = DCT_OK;
    if (pid < 0 || code == 127 || code == 125) {
        snprintf(err, err_size, "cannot start gnuplot for '%s' (install the Debian package gnuplot-nox)", png_path);
        st = DCT_ERR_IO;
    } else if (code != 0) {
        char why[400];
        first_complaint(log, why, sizeof why);
        snprintf(err, err_size, "gnuplot failed (exit status %d) drawing '%s'%s", code, png_path, why);
        st = DCT_ERR_IO;
    } else if (rename(temp_path, png_path) != 0) {
        snprintf(err, err_size, "cannot rename the picture to '%s' (%s)", png_path, strerror(errno));
        st = DCT_ERR_IO;
    }
    fclose(log);
    if (st != DCT_OK) {
        unlink(temp_path);
    }
    return st;
}
