// SPDX-License-Identifier: MIT
/// `dctcal --version` and `dctcal version`: the project version and the git revision of the
/// source the binary was built from; no other argument accepted.
#include <stdbool.h>
#include <stdlib.h>
#include <sys/wait.h>

#include "check.h"
#include "cli_run.h"

/// Runs `BINARY args 2>&1`, captures the output into out, returns the exit code (-1 on error).
static int run_binary(const char *args, char *out, size_t out_size)
{
    return cli_runf(out, out_size, "'%s' %s", DCTCAL_BINARY, args);
}

/// The checkout's revision as git reports it now, or "unknown" when git cannot tell.
static void source_revision(char *rev, size_t size)
{
    snprintf(rev, size, "unknown");
    size_t len = strlen(DCTCAL_SOURCE_DIR) + 64;
    char *cmd = malloc(len);
    if (!cmd) return;
    snprintf(cmd, len, "git -C '%s' rev-parse --short HEAD 2>/dev/null", DCTCAL_SOURCE_DIR);
    FILE *p = popen(cmd, "r");
    free(cmd);
    char buf[128] = "";
    bool got = p && fgets(buf, sizeof buf, p) != NULL;
    if (p && pclose(p) == 0 && got) {
        buf[strcspn(buf, "\n")] = '\0';
        snprintf(rev, size, "%s", buf);
    }
}

int main(void)
{
    char expected[256], rev[128], out[4096], again[4096];
    source_revision(rev, sizeof rev);
    snprintf(expected, sizeof expected, "dctcal %s (git %s)\n", DCTCAL_PROJECT_VERSION, rev);

    CHECK(run_binary("--version", out, sizeof out) == 0);
    CHECK(strcmp(out, expected) == 0);
    if (strcmp(out, expected) != 0) fprintf(stderr, "got '%s', expected '%s'\n", out, expected);
    CHECK(run_binary("version", again, sizeof again) == 0);
    CHECK(strcmp(again, out) == 0);

    // Extra arguments are a bad command line, named in the message.
    CHECK(run_binary("--version now", out, sizeof out) == 2);
    CHECK_STR_CONTAINS(out, "unexpected argument 'now'");
    CHECK(run_binary("version --verbose", out, sizeof out) == 2);
    CHECK_STR_CONTAINS(out, "'--verbose'");

    // The command list names it.
    CHECK(run_binary("--help", out, sizeof out) == 0);
    CHECK_STR_CONTAINS(out, "--version");
    return check_report("test_version");
}
