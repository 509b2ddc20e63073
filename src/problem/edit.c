// SPDX-License-Identifier: MIT
/// Editing a problem file's YAML node tree (include/dctcal/problem_edit.h). libyaml's document
/// API keeps every node the file has; an edit adds new nodes and repoints the mapping pair, so
/// no node libyaml owns is changed in place and the emitter dumps only what the root reaches.
#include "dctcal/problem_edit.h"

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <yaml.h>

#include "base/grow.h"
#include "base/utf8.h"
#include "dctcal/fsutil.h"

struct dct_problem_doc {
    yaml_document_t doc;
    char path[DCT_PATH_MAX];
};

enum {
    PATH_PARTS = 16,
    KEY_CAP = 128
};

void dct_number_text(double v, char *out, size_t out_size)
{
    if (v == 0.0) v = 0.0; // -0 reads as a signed zero, which the loader refuses
    double a = fabs(v);
    if (a >= 1e-4 && a < 1e15) { // plain decimals where they are short: 750, not 7.5e+02
        for (int d = 0; d <= 20; ++d) {
            snprintf(out, out_size, "%.*f", d, v);
            if (strtod(out, NULL) == v && strlen(out) <= 24) return;
        }
    }
    for (int p = 1; p <= 17; ++p) {
        snprintf(out, out_size, "%.*g", p, v);
        if (strtod(out, NULL) == v) return;
    }
}

dct_status dct_problem_doc_read(const char *path, dct_problem_doc **out, char *err, size_t err_size)
{
    *out = NULL;
    FILE *fp = fopen(path, "rb");
    if (!fp) {
        snprintf(err, err_size, "%s: cannot open: %s", path, strerror(errno));
        return DCT_ERR_IO;
    }
    dct_problem_doc *d = calloc(1, sizeof *d);
    yaml_parser_t parser;
    if (!d || !yaml_parser_initialize(&parser)) {
        free(d);
        fclose(fp);
        snprintf(err, err_size, "out of memory");
        return DCT_ERR_NOMEM;
    }
    snprintf(d->path, sizeof d->path, "%s", path);
    yaml_parser_set_input_file(&parser, fp);
    int ok = yaml_parser_load(&parser, &d->doc);
    dct_status st = DCT_OK;
    if (!ok) {
        snprintf(err, err_size, "%s:%zu: %s", path, parser.problem_mark.line + 1,
                 parser.problem ? parser.problem : "YAML error");
        st = DCT_ERR_PARSE;
    } else {
        yaml_node_t *root = yaml_document_get_root_node(&d->doc);
        if (!root || root->type != YAML_MAPPING_NODE) {
            snprintf(err, err_size, "%s: the top level is not a mapping", path);
            yaml_document_delete(&d->doc);
            st = DCT_ERR_PARSE;
        }
    }
    yaml_parser_delete(&parser);
    fclose(fp);
    if (st != DCT_OK) {
        free(d);
        return st;
    }
    *out = d;
    return DCT_OK;
}

void dct_problem_doc_free(dct_problem_doc *doc)
{
    if (!doc) return;
    yaml_document_delete(&doc->doc);
    free(doc);
}

/// One step of a key path: a key, or an index into a sequence.
typedef struct path_part {
    char key[KEY_CAP];
    long index; ///< >= 0: a sequence index; -1: a key
} path_part;

static dct_status split_path(const char *path, path_part parts[PATH_PARTS], size_t *count, char *err, size_t err_size)
{
    size_t n = 0;
    const char *s = path;
    while (*s) {
        if (n == PATH_PARTS) break;
        if (*s == '[') {
            char *end = NULL;
            long i = strtol(s + 1, &end, 10);
            if (end == s + 1 || *end != ']' || i < 0) break;
            parts[n].key[0] = '\0';
            parts[n++].index = i;
            s = end + 1;
            if (*s == '.') ++s;
            continue;
        }
        size_t len = strcspn(s, ".[");
        if (len == 0 || len >= KEY_CAP) break;
        memcpy(parts[n].key, s, len);
        parts[n].key[len] = '\0';
        parts[n++].index = -1;
        s += len;
        if (*s == '.') ++s;
    }
    if (*s || n == 0) {
        snprintf(err, err_size, "key path '%s': malformed", path);
        return DCT_ERR_VALUE;
    }
    *count = n;
    return DCT_OK;
}

/// The pair of mapping `map` whose key is `key`, or NULL.
static yaml_node_pair_t *find_pair(yaml_document_t *doc, yaml_node_t *map, const char *key)
{
    for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top; ++p) {
        yaml_node_t *k = yaml_document_get_node(doc, p->key);
        if (k && k->type == YAML_SCALAR_NODE && strcmp((const char *)k->data.scalar.value, key) == 0) return p;
    }
    return NULL;
}

static int add_scalar(yaml_document_t *doc, const char *text, yaml_scalar_style_t style)
{
    return yaml_document_add_scalar(doc, NULL, (yaml_char_t *)(uintptr_t)text, (int)strlen(text), style);
}

/// Walks to the parent of the last part, creating missing mappings when `create`; returns the
/// parent node's id (0: not found, message in err).
static int walk(dct_problem_doc *d, const char *path, const path_part *parts, size_t count, bool create, char *err,
                size_t err_size)
{
    yaml_document_t *doc = &d->doc;
    int id = 1; // the root
    for (size_t i = 0; i + 1 < count; ++i) {
        yaml_node_t *node = yaml_document_get_node(doc, id);
        bool next_is_index = parts[i + 1].index >= 0;
        if (parts[i].index >= 0) {
            long have = node->type == YAML_SEQUENCE_NODE
                            ? (long)(node->data.sequence.items.top - node->data.sequence.items.start)
                            : -1;
            if (create && parts[i].index == have) { // one past the end: append a new entry
                int c = next_is_index ? yaml_document_add_sequence(doc, NULL, YAML_BLOCK_SEQUENCE_STYLE)
                                      : yaml_document_add_mapping(doc, NULL, YAML_BLOCK_MAPPING_STYLE);
                if (!c || !yaml_document_append_sequence_item(doc, id, c)) {
                    snprintf(err, err_size, "out of memory");
                    return 0;
                }
                id = c;
                continue;
            }
            if (parts[i].index >= have) {
                snprintf(err, err_size, "key path '%s': no entry [%ld]", path, parts[i].index);
                return 0;
            }
            id = node->data.sequence.items.start[parts[i].index];
            continue;
        }
        if (node->type != YAML_MAPPING_NODE) {
            snprintf(err, err_size, "key path '%s': '%s' is not inside a mapping", path, parts[i].key);
            return 0;
        }
        yaml_node_pair_t *p = find_pair(doc, node, parts[i].key);
        if (p) {
            id = p->value;
            continue;
        }
        if (!create) {
            snprintf(err, err_size, "key path '%s': no key '%s'", path, parts[i].key);
            return 0;
        }
        int k = add_scalar(doc, parts[i].key, YAML_PLAIN_SCALAR_STYLE);
        int m = next_is_index ? yaml_document_add_sequence(doc, NULL, YAML_BLOCK_SEQUENCE_STYLE)
                              : yaml_document_add_mapping(doc, NULL, YAML_BLOCK_MAPPING_STYLE);
        if (!k || !m || !yaml_document_append_mapping_pair(doc, id, k, m)) {
            snprintf(err, err_size, "out of memory");
            return 0;
        }
        id = m;
    }
    yaml_node_t *parent = yaml_document_get_node(doc, id);
    bool index = parts[count - 1].index >= 0;
    if (parent->type != (index ? YAML_SEQUENCE_NODE : YAML_MAPPING_NODE)) {
        snprintf(err, err_size, "key path '%s': the last part is %s", path,
                 index ? "an index but not inside a sequence" : "a key but not inside a mapping");
        return 0;
    }
    if (index && parts[count - 1].index >= parent->data.sequence.items.top - parent->data.sequence.items.start) {
        snprintf(err, err_size, "key path '%s': no entry [%ld]", path, parts[count - 1].index);
        return 0;
    }
    return id;
}

/// Sets path's value to the node `value` (a node id of the document).
static dct_status set_node(dct_problem_doc *d, const char *path, int value, char *err, size_t err_size)
{
    path_part parts[PATH_PARTS];
    size_t count = 0;
    dct_status st = split_path(path, parts, &count, err, err_size);
    if (st != DCT_OK) return st;
    if (!value) {
        snprintf(err, err_size, "out of memory");
        return DCT_ERR_NOMEM;
    }
    int parent = walk(d, path, parts, count, true, err, err_size);
    if (!parent) return DCT_ERR_VALUE;
    yaml_node_t *map = yaml_document_get_node(&d->doc, parent);
    if (parts[count - 1].index >= 0) { // an entry of a sequence: the item now names the new node
        map->data.sequence.items.start[parts[count - 1].index] = value;
        return DCT_OK;
    }
    yaml_node_pair_t *p = find_pair(&d->doc, map, parts[count - 1].key);
    if (p) {
        p->value = value;
        return DCT_OK;
    }
    int k = add_scalar(&d->doc, parts[count - 1].key, YAML_PLAIN_SCALAR_STYLE);
    if (!k || !yaml_document_append_mapping_pair(&d->doc, parent, k, value)) {
        snprintf(err, err_size, "out of memory");
        return DCT_ERR_NOMEM;
    }
    return DCT_OK;
}

dct_status dct_problem_doc_set_number(dct_problem_doc *doc, const char *path, double v, char *err, size_t err_size)
{
    if (!isfinite(v)) {
        snprintf(err, err_size, "key path '%s': value %g is not finite", path, v);
        return DCT_ERR_VALUE;
    }
    char text[40];
    dct_number_text(v, text, sizeof text);
    return set_node(doc, path, add_scalar(&doc->doc, text, YAML_PLAIN_SCALAR_STYLE), err, err_size);
}

dct_status dct_problem_doc_set_word(dct_problem_doc *doc, const char *path, const char *word, char *err,
                                    size_t err_size)
{
    return set_node(doc, path, add_scalar(&doc->doc, word, YAML_PLAIN_SCALAR_STYLE), err, err_size);
}

dct_status dct_problem_doc_set_string(dct_problem_doc *doc, const char *path, const char *text, char *err,
                                      size_t err_size)
{
    return set_node(doc, path, add_scalar(&doc->doc, text, YAML_DOUBLE_QUOTED_SCALAR_STYLE), err, err_size);
}

dct_status dct_problem_doc_set_numbers(dct_problem_doc *doc, const char *path, const double *v, size_t count, char *err,
                                       size_t err_size)
{
    int seq = yaml_document_add_sequence(&doc->doc, NULL, YAML_FLOW_SEQUENCE_STYLE);
    for (size_t i = 0; seq && i < count; ++i) {
        char text[40];
        if (!isfinite(v[i])) {
            snprintf(err, err_size, "key path '%s': entry %zu is not finite", path, i);
            return DCT_ERR_VALUE;
        }
        dct_number_text(v[i], text, sizeof text);
        int item = add_scalar(&doc->doc, text, YAML_PLAIN_SCALAR_STYLE);
        if (!item || !yaml_document_append_sequence_item(&doc->doc, seq, item)) seq = 0;
    }
    return set_node(doc, path, seq, err, err_size);
}

dct_status dct_problem_doc_remove(dct_problem_doc *doc, const char *path, char *err, size_t err_size)
{
    path_part parts[PATH_PARTS];
    size_t count = 0;
    dct_status st = split_path(path, parts, &count, err, err_size);
    if (st != DCT_OK) return st;
    char quiet[8];
    if (parts[count - 1].index >= 0) {
        snprintf(err, err_size, "key path '%s': only a key can be removed", path);
        return DCT_ERR_VALUE;
    }
    int parent = walk(doc, path, parts, count, false, quiet, sizeof quiet);
    if (!parent) return DCT_OK;
    yaml_node_t *map = yaml_document_get_node(&doc->doc, parent);
    yaml_node_pair_t *p = find_pair(&doc->doc, map, parts[count - 1].key);
    if (!p) return DCT_OK;
    // Shift the later pairs down: the removed pair's nodes stay in the document, unreachable.
    memmove(p, p + 1, (size_t)(map->data.mapping.pairs.top - (p + 1)) * sizeof *p);
    map->data.mapping.pairs.top--;
    return DCT_OK;
}

bool dct_problem_doc_has(const dct_problem_doc *doc, const char *path)
{
    path_part parts[PATH_PARTS];
    size_t count = 0;
    char quiet[8];
    if (split_path(path, parts, &count, quiet, sizeof quiet) != DCT_OK) return false;
    dct_problem_doc *d = (dct_problem_doc *)(uintptr_t)doc;
    int parent = walk(d, path, parts, count, false, quiet, sizeof quiet);
    if (parent && parts[count - 1].index >= 0) return true; // walk checked that the entry exists
    return parent && find_pair(&d->doc, yaml_document_get_node(&d->doc, parent), parts[count - 1].key) != NULL;
}

/// The emitter's output: a growing buffer.
typedef struct out_buffer {
    char *data;
    size_t len, cap;
    bool failed;
} out_buffer;

static int write_handler(void *user, unsigned char *bytes, size_t size)
{
    out_buffer *b = user;
    char *grown = dct_grow(b->data, &b->cap, b->len + size + 1, 1, 4096);
    if (!grown) {
        b->failed = true;
        return 0;
    }
    b->data = grown;
    memcpy(b->data + b->len, bytes, size);
    b->len += size;
    return 1;
}

/// Copies node `id` of src into dst (libyaml's dump consumes the document it is given).
static int copy_node(yaml_document_t *dst, yaml_document_t *src, int id)
{
    yaml_node_t *n = yaml_document_get_node(src, id);
    if (!n) return 0;
    if (n->type == YAML_SCALAR_NODE) {
        return yaml_document_add_scalar(dst, n->tag, n->data.scalar.value, (int)n->data.scalar.length,
                                        n->data.scalar.style);
    }
    if (n->type == YAML_SEQUENCE_NODE) {
        int s = yaml_document_add_sequence(dst, n->tag, n->data.sequence.style);
        for (yaml_node_item_t *it = n->data.sequence.items.start; s && it < n->data.sequence.items.top; ++it) {
            int c = copy_node(dst, src, *it);
            if (!c || !yaml_document_append_sequence_item(dst, s, c)) s = 0;
        }
        return s;
    }
    int m = yaml_document_add_mapping(dst, n->tag, n->data.mapping.style);
    for (yaml_node_pair_t *p = n->data.mapping.pairs.start; m && p < n->data.mapping.pairs.top; ++p) {
        int k = copy_node(dst, src, p->key);
        int v = k ? copy_node(dst, src, p->value) : 0;
        if (!v || !yaml_document_append_mapping_pair(dst, m, k, v)) m = 0;
    }
    return m;
}

static dct_status emit(const dct_problem_doc *doc, out_buffer *b)
{
    yaml_document_t copy;
    if (!yaml_document_initialize(&copy, NULL, NULL, NULL, 1, 1)) return DCT_ERR_NOMEM;
    yaml_document_t *src = (yaml_document_t *)(uintptr_t)&doc->doc;
    if (!copy_node(&copy, src, 1)) {
        yaml_document_delete(&copy);
        return DCT_ERR_NOMEM;
    }
    yaml_emitter_t em;
    if (!yaml_emitter_initialize(&em)) {
        yaml_document_delete(&copy);
        return DCT_ERR_NOMEM;
    }
    yaml_emitter_set_output(&em, write_handler, b);
    yaml_emitter_set_unicode(&em, 1);
    yaml_emitter_set_width(&em, 100);
    int ok = yaml_emitter_open(&em);
    if (ok) {
        ok = yaml_emitter_dump(&em, &copy); // destroys the copy, even when it fails
    } else {
        yaml_document_delete(&copy);
    }
    ok = ok && yaml_emitter_close(&em) && yaml_emitter_flush(&em);
    yaml_emitter_delete(&em);
    return ok && !b->failed ? DCT_OK : DCT_ERR_NOMEM;
}

/// The header as YAML comment lines: every line break YAML knows (\n, \r, NEL, LS, PS) starts a
/// new "# " line, other control bytes and invalid UTF-8 are written '?', so no text in it (a file name with a
/// carriage return) can end the comment and be read as a key.
static bool write_header(FILE *fp, const char *header)
{
    if (!header || !*header) return true;
    bool ok = fputs("# ", fp) >= 0;
    for (const unsigned char *c = (const unsigned char *)header; ok && *c; ++c) {
        bool unicode_break =
            (c[0] == 0xC2 && c[1] == 0x85) || (c[0] == 0xE2 && c[1] == 0x80 && (c[2] == 0xA8 || c[2] == 0xA9));
        if (*c == '\n' || *c == '\r' || unicode_break) {
            c += unicode_break ? (c[0] == 0xC2 ? 1 : 2) : (*c == '\r' && c[1] == '\n');
            ok = fputs(c[1] ? "\n# " : "", fp) >= 0;
        } else if (*c >= 0x80) { // valid UTF-8 as it is, else '?' (the loader reads UTF-8 only)
            size_t n = dct_utf8_sequence(c);
            ok = n ? fwrite(c, 1, n, fp) == n : fputc('?', fp) != EOF;
            c += n ? n - 1 : 0;
        } else {
            ok = fputc(*c < 0x20 || *c == 0x7F ? '?' : *c, fp) != EOF;
        }
    }
    return ok && fputc('\n', fp) != EOF;
}

dct_status dct_problem_doc_write(const dct_problem_doc *doc, const char *path, const char *header, char *err,
                                 size_t err_size)
{
    out_buffer b = {0};
    if (emit(doc, &b) != DCT_OK) {
        free(b.data);
        snprintf(err, err_size, "%s: cannot write the YAML (out of memory)", path);
        return DCT_ERR_NOMEM;
    }
    dct_atomic_file f;
    if (dct_atomic_open(&f, path) != DCT_OK) {
        free(b.data);
        snprintf(err, err_size, "%s: cannot create: %s", path, strerror(errno));
        return DCT_ERR_IO;
    }
    bool ok = write_header(f.fp, header);
    ok = ok && fwrite(b.data, 1, b.len, f.fp) == b.len;
    free(b.data);
    if (!ok) {
        dct_atomic_abort(&f);
        snprintf(err, err_size, "%s: write failed", path);
        return DCT_ERR_IO;
    }
    if (dct_atomic_commit(&f) != DCT_OK) {
        snprintf(err, err_size, "%s: cannot write: %s", path, strerror(errno));
        return DCT_ERR_IO;
    }
    return DCT_OK;
}
