// SPDX-License-Identifier: MIT
// SHA-256 of a file (the calibration tables' provenance names the problem file by it), with
// nettle's implementation (README "Dependencies").
#include "dctcal/fsutil.h"

#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <nettle/sha2.h>

static void hex_digest(struct sha256_ctx *ctx, char out[65])
{
    uint8_t digest[SHA256_DIGEST_SIZE];
    sha256_digest(ctx, sizeof digest, digest);
    static const char hex[] = "0123456789abcdef";
    for (size_t i = 0; i < sizeof digest; ++i) {
        out[2 * i] = hex[digest[i] >> 4];
        out[2 * i + 1] = hex[digest[i] & 0x0f];
    }
    out[2 * SHA256_DIGEST_SIZE] = '\0';
}

void dct_bytes_sha256(const unsigned char *bytes, size_t len, char out[65])
{
    struct sha256_ctx ctx;
    sha256_init(&ctx);
    sha256_update(&ctx, len, len ? bytes : (const uint8_t *)"");
    hex_digest(&ctx, out);
}

dct_status dct_file_sha256(const char *path, char out[65])
{
    out[0] = '\0';
    FILE *f = path && path[0] ? fopen(path, "rb") : NULL;
    if (!f) {
        return DCT_ERR_IO;
    }
    struct sha256_ctx ctx;
    sha256_init(&ctx);
    uint8_t buf[65536];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, f)) > 0) {
        sha256_update(&ctx, n, buf);
    }
    bool failed = ferror(f) != 0;
    fclose(f);
    if (failed) {
        return DCT_ERR_IO;
    }
    hex_digest(&ctx, out);
    return DCT_OK;
}
