// SPDX-License-Identifier: MIT
/// Shared helpers of the tests that drive the dctcal binary as a user does (test_cli,
/// test_hostile_*, test_duplicate_shifts, test_version): run a command and capture what it
/// prints and its exit code, read a whole file, make and remove a temporary folder.
/// Linked into those tests by tests/CMakeLists.txt (cli_run.c). No CHECK here: the tests
/// assert on what these return.
#ifndef DCTCAL_TESTS_CLI_RUN_H
#define DCTCAL_TESTS_CLI_RUN_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>
#include <sys/types.h>

#if defined(__GNUC__)
#define CLI_RUN_PRINTF(fmt_index, first_arg) __attribute__((format(printf, fmt_index, first_arg)))
#else
#define CLI_RUN_PRINTF(fmt_index, first_arg)
#endif

/// Runs the shell command `cmd` with stderr joined to stdout and captures the first
/// out_size - 1 bytes of the output into `out` (NUL-terminated; the rest is read and
/// dropped, so a talkative command never blocks on a full pipe). Returns the exit code, or
/// -1 when the command could not run or did not exit normally. No length limit on cmd.
int cli_run(const char *cmd, char *out, size_t out_size);

/// cli_run of the command printf-formatted from fmt.
CLI_RUN_PRINTF(3, 4)
int cli_runf(char *out, size_t out_size, const char *fmt, ...);

/// cli_run under `timeout` (DCTCAL_TEST_TIMEOUT seconds, default 120: sanitizer builds are
/// slow), so a command that would never finish fails the check instead of hanging the suite
/// (timeout's exit code 124).
int cli_run_timed(const char *cmd, char *out, size_t out_size);

/// Starts DCTCAL_BINARY with args (NULL-terminated, without the binary; at most 62) without a
/// shell, so every byte of an argument reaches it as is. stdout and stderr go to the file
/// `log`; the child works in `dir` (NULL: the current folder). A non-zero fsize_limit_bytes
/// sets RLIMIT_FSIZE with SIGXFSZ ignored: a write past it fails with EFBIG, like a full disk.
pid_t cli_spawn(const char *const *args, const char *dir, const char *log, size_t fsize_limit_bytes);

/// Waits for a child of cli_spawn: its exit code, 128 + the signal that ended it, or -1.
int cli_wait(pid_t pid);

/// The whole file (NUL-terminated, so text can be searched; *size, if not NULL, gets its
/// length); NULL when it cannot be read. The caller frees it.
char *cli_read_text(const char *path, size_t *size);

/// Whether path names something that exists (stat succeeds).
bool cli_exists(const char *path);

/// Makes a private folder /tmp/dctcal_<name>_XXXXXX into dir (size >= 64); false (with a
/// message on stderr) when it cannot.
bool cli_temp_dir(char *dir, size_t size, const char *name);
/// Copies problems/sedan_dct6.labels.yaml into dir: a copy of the default problem written
/// there finds its label map (calibration.label_map is relative to the problem file).
/// cli_temp_dir does it for every test folder.
bool cli_copy_label_map(const char *dir);

/// rm -rf path; a message on stderr when that fails.
void cli_remove_tree(const char *path);

/// The JSON document in the file at path (jansson, duplicate keys refused), or NULL with the
/// reason on stderr. The caller json_decref()s it.
json_t *cli_read_json(const char *path);

/// The number at doc[key] (NaN when absent or not a number).
double cli_json_number(const json_t *doc, const char *key);

/// The string at doc[key] ("" when absent or not a string).
const char *cli_json_string(const json_t *doc, const char *key);

/// The first value under `key` anywhere in doc (depth-first, objects and arrays), or NULL.
const json_t *cli_json_find(const json_t *doc, const char *key);

#endif
