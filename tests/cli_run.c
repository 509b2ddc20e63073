// SPDX-License-Identifier: MIT
// The shared helpers of the CLI-level tests (cli_run.h).
#include "cli_run.h"

#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "base/grow.h"

int cli_run(const char *cmd, char *out, size_t out_size)
{
    static const char redirect[] = " 2>&1";
    size_t size = strlen(cmd) + sizeof redirect;
    char *full = malloc(size);
    out[0] = '\0';
    if (!full) return -1;
    snprintf(full, size, "%s%s", cmd, redirect);
    FILE *p = popen(full, "r");
    free(full);
    if (!p) return -1;
    size_t n = fread(out, 1, out_size - 1, p);
    out[n] = '\0';
    char sink[4096];
    while (fread(sink, 1, sizeof sink, p) > 0) {
    }
    int rc = pclose(p);
    return rc != -1 && WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

int cli_runf(char *out, size_t out_size, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int len = vsnprintf(NULL, 0, fmt, ap);
    va_end(ap);
    char *cmd = len >= 0 ? malloc((size_t)len + 1) : NULL;
    out[0] = '\0';
    if (!cmd) return -1;
    va_start(ap, fmt);
    vsnprintf(cmd, (size_t)len + 1, fmt, ap);
    va_end(ap);
    int rc = cli_run(cmd, out, out_size);
    free(cmd);
    return rc;
}

int cli_run_timed(const char *cmd, char *out, size_t out_size)
{
    const char *limit = getenv("DCTCAL_TEST_TIMEOUT");
    return cli_runf(out, out_size, "timeout %s %s", limit ? limit : "120", cmd);
}

pid_t cli_spawn(const char *const *args, const char *dir, const char *log, size_t fsize_limit_bytes)
{
    const char *argv[64] = {DCTCAL_BINARY};
    for (size_t i = 0; args[i] && i < 62; ++i) argv[i + 1] = args[i];
    fflush(stdout);
    fflush(stderr);
    pid_t pid = fork();
    if (pid == 0) {
        int fd = open(log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd < 0 || (dir && chdir(dir) != 0)) _exit(99);
        dup2(fd, STDOUT_FILENO);
        dup2(fd, STDERR_FILENO);
        if (fsize_limit_bytes) {
            signal(SIGXFSZ, SIG_IGN);
            struct rlimit rl = {(rlim_t)fsize_limit_bytes, (rlim_t)fsize_limit_bytes};
            setrlimit(RLIMIT_FSIZE, &rl);
        }
        execv(DCTCAL_BINARY, (char *const *)argv);
        _exit(127);
    }
    return pid;
}

int cli_wait(pid_t pid)
{
    int status = 0;
    if (waitpid(pid, &status, 0) != pid) return -1;
    return WIFSIGNALED(status) ? 128 + WTERMSIG(status) : WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

char *cli_read_text(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    char *buf = NULL;
    size_t n = 0, cap = 0;
    bool ok = true;
    for (;;) {
        char *grown = dct_grow(buf, &cap, n + 4096 + 1, 1, 8192);
        if (!grown) {
            ok = false;
            break;
        }
        buf = grown;
        size_t got = fread(buf + n, 1, 4096, f);
        n += got;
        if (got == 0) break;
    }
    ok = ok && !ferror(f);
    fclose(f);
    if (!ok) {
        free(buf);
        return NULL;
    }
    buf[n] = '\0';
    if (size) *size = n;
    return buf;
}

bool cli_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

bool cli_temp_dir(char *dir, size_t size, const char *name)
{
    snprintf(dir, size, "/tmp/dctcal_%s_XXXXXX", name);
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return false;
    }
    return cli_copy_label_map(dir);
}

bool cli_copy_label_map(const char *dir)
{
    char out[256];
    if (cli_runf(out, sizeof out, "cp problems/sedan_dct6.labels.yaml '%s/'", dir) != 0) {
        fprintf(stderr, "cannot copy the label map into %s\n", dir);
        return false;
    }
    return true;
}

void cli_remove_tree(const char *path)
{
    char out[256];
    if (cli_runf(out, sizeof out, "rm -rf '%s'", path) != 0) fprintf(stderr, "could not remove %s\n", path);
}

json_t *cli_read_json(const char *path)
{
    json_error_t e;
    json_t *doc = json_load_file(path, JSON_REJECT_DUPLICATES, &e);
    if (doc == NULL) {
        fprintf(stderr, "%s:%d: not valid JSON: %s\n", path, e.line, e.text);
    }
    return doc;
}

double cli_json_number(const json_t *doc, const char *key)
{
    const json_t *v = json_object_get(doc, key);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

const json_t *cli_json_find(const json_t *doc, const char *key)
{
    if (json_is_object(doc)) {
        const json_t *v = json_object_get(doc, key);
        if (v != NULL) {
            return v;
        }
        const char *k;
        json_t *m;
        json_object_foreach((json_t *)doc, k, m)
        {
            const json_t *found = cli_json_find(m, key);
            if (found != NULL) {
                return found;
            }
        }
    } else if (json_is_array(doc)) {
        for (size_t i = 0; i < json_array_size(doc); ++i) {
            const json_t *found = cli_json_find(json_array_get(doc, i), key);
            if (found != NULL) {
                return found;
            }
        }
    }
    return NULL;
}

const char *cli_json_string(const json_t *doc, const char *key)
{
    const char *s = json_string_value(json_object_get(doc, key));
    return s != NULL ? s : "";
}
