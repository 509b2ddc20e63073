// SPDX-License-Identifier: MIT
/// File-system helpers: directories and all-or-nothing file writes.
#ifndef DCTCAL_FSUTIL_H
#define DCTCAL_FSUTIL_H

#include <stdbool.h>
#include <stdio.h>

#include "dctcal/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/// Creates a directory and its parents (like mkdir -p). DCT_ERR_IO on failure.
dct_status dct_mkdirs(const char *path);
/// Like dct_mkdirs; also copies into `created` the topmost folder it had to create ("" if
/// none), so that a failed run can remove what it made.
dct_status dct_mkdirs_noting(const char *path, char *created, size_t created_size);

/// Removes a file or a folder with everything in it (like rm -rf; symbolic links are
/// removed, never followed). DCT_OK also when `path` does not exist.
dct_status dct_remove_tree(const char *path);

/// An output file being written: data go to `temp_path` until commit renames it.
typedef struct dct_atomic_file {
    FILE *fp;
    char path[4096];
    char temp_path[4096];
} dct_atomic_file;

/// Creates the file `path` whose last `suffix_len` (<= 16) characters are replaced by a
/// fresh name (like mkstemp, O_EXCL and O_NOFOLLOW), with mode 0666 minus the umask like
/// any new file, so every output (data and pictures) gets the same mode: 0644 under the
/// usual umask 022. Returns the open descriptor (write-only), -1 with errno on failure.
int dct_create_exclusive(char *path, size_t suffix_len);

/// Opens a temporary file beside `path` (dct_create_exclusive: O_EXCL, never through a
/// symbolic link; mode 0666 minus the umask, kept by the rename). DCT_ERR_IO
/// on failure, also for a NULL or "" path or one too long for its temporary name.
dct_status dct_atomic_open(dct_atomic_file *f, const char *path);
/// Flushes, syncs and renames over the target; on any error removes the temp file and leaves
/// errno at the first failure's (ENOSPC on a full disk).
dct_status dct_atomic_commit(dct_atomic_file *f);
/// Abandons the write: closes and removes the temp file. Safe to call twice.
void dct_atomic_abort(dct_atomic_file *f);

/// Linux PATH_MAX: the longest path (with its NUL) any file function takes.
#define DCT_PATH_MAX 4096

/// Joins dir and name into out (size out_size). Returns out; when the path does not fit,
/// out is "" (never a truncated path: every open of "" fails with ENOENT) and
/// dct_path_fits(out) is false.
char *dct_path_join(char *out, size_t out_size, const char *dir, const char *name);
/// False for the "" that dct_path_join leaves when a path does not fit.
bool dct_path_fits(const char *joined);

/// SHA-256 (FIPS 180-4) of the file's bytes as 64 lower-case hex digits and a NUL in `out`
/// (src/base/sha256.c, with nettle). DCT_ERR_IO when the file cannot be opened or read
/// (`out` is then ""). The calibration tables name the problem file by it.
dct_status dct_file_sha256(const char *path, char out[65]);
/// SHA-256 of len bytes as 64 lower-case hex digits.
void dct_bytes_sha256(const unsigned char *bytes, size_t len, char out[65]);

#ifdef __cplusplus
}
#endif

#endif
