// SPDX-License-Identifier: MIT
/// Readers for tests/test_tables.c: files and folders, an RFC 4180 CSV reader, a DCM block
/// reader and libxml2 helpers for the CDFX. Included once, by test_tables.c only.
#ifndef DCTCAL_TESTS_TABLES_READ_H
#define DCTCAL_TESTS_TABLES_READ_H

#include <dirent.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <libxml/parser.h>
#include <libxml/tree.h>

#ifndef TABLES_READ_MAXV
#define TABLES_READ_MAXV 64
#endif
enum {
    MAXV = TABLES_READ_MAXV
};

/* ---- file helpers ------------------------------------------------------ */

static char *read_text(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        return NULL;
    }
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = malloc((size_t)n + 1);
    size_t got = fread(s, 1, (size_t)n, f);
    s[got] = '\0';
    fclose(f);
    return s;
}

static bool exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

static void remove_tree(const char *path)
{
    struct stat st;
    if (lstat(path, &st) != 0) {
        return;
    }
    if (S_ISDIR(st.st_mode)) {
        DIR *d = opendir(path);
        struct dirent *e;
        while (d && (e = readdir(d)) != NULL) {
            if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) {
                char child[4096];
                snprintf(child, sizeof child, "%s/%s", path, e->d_name);
                remove_tree(child);
            }
        }
        if (d) {
            closedir(d);
        }
        rmdir(path);
    } else {
        unlink(path);
    }
}

/// Number of directory entries whose name contains ".tmp" (left-over temporaries).
static int count_temporaries(const char *dir)
{
    int n = 0;
    DIR *d = opendir(dir);
    struct dirent *e;
    while (d && (e = readdir(d)) != NULL) {
        n += strstr(e->d_name, ".tmp") != NULL;
    }
    if (d) {
        closedir(d);
    }
    return n;
}

static void make_temp_dir(char *out, size_t size)
{
    snprintf(out, size, "/tmp/test_tables_XXXXXX");
    if (!mkdtemp(out)) {
        perror("mkdtemp");
        exit(2);
    }
}

static void join(char *out, size_t size, const char *dir, const char *name)
{
    snprintf(out, size, "%s/%s", dir, name);
}

/* ---- CSV reader -------------------------------------------------------- */

enum {
    CSV_ROWS = 48,
    CSV_COLS = 32,
    CSV_CELL = 128
};

typedef struct csv_table {
    int rows, cols;
    char header[CSV_COLS][CSV_CELL];
    char cell[CSV_ROWS][CSV_COLS][CSV_CELL];
} csv_table;

/// RFC 4180 reader: quoted fields, doubled quotes, newlines inside quotes.
static bool csv_read(const char *text, csv_table *out)
{
    memset(out, 0, sizeof *out);
    int row = -1, col = 0;
    size_t len = 0;
    char field[CSV_CELL];
    const char *p = text;
    while (*p == '#') { // provenance lines before the header
        p = strchr(p, '\n');
        p = p ? p + 1 : "";
    }
    while (*p) {
        bool quoted = false;
        len = 0;
        if (*p == '"') {
            quoted = true;
            ++p;
        }
        for (;;) {
            if (quoted) {
                if (*p == '\0') {
                    return false;
                }
                if (*p == '"' && p[1] == '"') {
                    p += 2;
                    field[len++] = '"';
                    continue;
                }
                if (*p == '"') {
                    ++p;
                    quoted = false;
                    continue;
                }
            } else if (*p == ',' || *p == '\n' || *p == '\0') {
                break;
            }
            if (len + 1 < CSV_CELL) {
                field[len++] = *p;
            }
            ++p;
        }
        field[len] = '\0';
        if (col >= CSV_COLS || row >= CSV_ROWS) {
            return false;
        }
        if (row < 0) {
            strcpy(out->header[col], field);
        } else {
            strcpy(out->cell[row][col], field);
        }
        ++col;
        if (*p == ',') {
            ++p;
            continue;
        }
        if (row < 0) {
            out->cols = col;
        } else if (col != out->cols) {
            return false;
        }
        col = 0;
        ++row;
        if (*p == '\n') {
            ++p;
        }
    }
    out->rows = row;
    return row > 0;
}

static int csv_col(const csv_table *c, const char *name)
{
    for (int i = 0; i < c->cols; ++i) {
        if (strcmp(c->header[i], name) == 0) {
            return i;
        }
    }
    fprintf(stderr, "CSV column '%s' missing\n", name);
    return -1;
}

static double csv_num(const csv_table *c, int row, const char *name)
{
    int col = csv_col(c, name);
    if (col < 0) {
        return NAN;
    }
    char *end;
    double v = strtod(c->cell[row][col], &end);
    return (end == c->cell[row][col] || *end) ? NAN : v;
}

/// |a - b| within what 10 printed significant digits allow.
static double printed_tol(double x)
{
    return 5e-10 * fabs(x) + 1e-300;
}

/* ---- DCM reader -------------------------------------------------------- */

typedef struct dcm_block {
    char kind[32];
    char name[128];
    int dims[2]; ///< declared sizes (nx, ny); 0 when absent
    char sstx[128], ssty[128];
    char unit_x[32], unit_y[32], unit_w[32];
    double x[MAXV], y[MAXV], w[MAXV * 8];
    int nx, ny, nw;
    int wert_per_y[MAXV]; ///< values on the WERT lines after each ST/Y
} dcm_block;

typedef struct dcm_file {
    bool header_ok;
    dcm_block blocks[24];
    int count;
    char comments[16384];
} dcm_file;

static void dcm_quoted(const char *s, char *out, size_t size)
{
    const char *a = strchr(s, '"'), *b = a ? strchr(a + 1, '"') : NULL;
    size_t n = (a && b) ? (size_t)(b - a - 1) : 0;
    n = n >= size ? size - 1 : n;
    memcpy(out, a ? a + 1 : "", n);
    out[n] = '\0';
}

static int dcm_numbers(const char *s, double *out, int *count, int cap)
{
    int k = 0;
    char *end;
    for (;;) {
        double v = strtod(s, &end);
        if (end == s) {
            break;
        }
        if (*count < cap) {
            out[(*count)++] = v;
        }
        ++k;
        s = end;
    }
    return k;
}

static void dcm_body_line(dcm_block *b, const char *l)
{
    if (strncmp(l, "*SSTX ", 6) == 0) {
        sscanf(l + 6, "%127s", b->sstx);
    } else if (strncmp(l, "*SSTY ", 6) == 0) {
        sscanf(l + 6, "%127s", b->ssty);
    } else {
        while (*l == ' ') {
            ++l;
        }
        if (strncmp(l, "EINHEIT_X", 9) == 0) {
            dcm_quoted(l, b->unit_x, sizeof b->unit_x);
        } else if (strncmp(l, "EINHEIT_Y", 9) == 0) {
            dcm_quoted(l, b->unit_y, sizeof b->unit_y);
        } else if (strncmp(l, "EINHEIT_W", 9) == 0) {
            dcm_quoted(l, b->unit_w, sizeof b->unit_w);
        } else if (strncmp(l, "ST/X", 4) == 0) {
            dcm_numbers(l + 4, b->x, &b->nx, MAXV);
        } else if (strncmp(l, "ST/Y", 4) == 0) {
            dcm_numbers(l + 4, b->y, &b->ny, MAXV);
        } else if (strncmp(l, "WERT", 4) == 0) {
            int k = dcm_numbers(l + 4, b->w, &b->nw, MAXV * 8);
            if (b->ny > 0 && b->ny <= MAXV) {
                b->wert_per_y[b->ny - 1] += k;
            }
        }
    }
}

/// Reads every block from its keyword line to END; '*' lines outside blocks are comments.
static bool dcm_read(const char *text, dcm_file *out)
{
    memset(out, 0, sizeof *out);
    dcm_block *b = NULL;
    const char *p = text;
    char line[1024];
    size_t co = 0;
    while (*p) {
        const char *e = strchr(p, '\n');
        size_t n = e ? (size_t)(e - p) : strlen(p);
        if (n >= sizeof line) {
            return false;
        }
        memcpy(line, p, n);
        line[n] = '\0';
        p = e ? e + 1 : p + n;
        if (b) {
            if (strcmp(line, "END") == 0) {
                b = NULL;
            } else {
                dcm_body_line(b, line);
            }
        } else if (line[0] == '*') {
            int w = snprintf(out->comments + co, sizeof out->comments - co, "%s\n", line);
            co += w > 0 && (size_t)w < sizeof out->comments - co ? (size_t)w : 0;
        } else if (strcmp(line, "KONSERVIERUNG_FORMAT 2.0") == 0) {
            out->header_ok = out->count == 0;
        } else if (line[0] != '\0') {
            if (out->count >= 24) {
                return false;
            }
            b = &out->blocks[out->count++];
            memset(b, 0, sizeof *b);
            if (sscanf(line, "%31s %127s %d %d", b->kind, b->name, &b->dims[0], &b->dims[1]) < 2) {
                return false;
            }
        }
    }
    return b == NULL;
}

static const dcm_block *dcm_find(const dcm_file *d, const char *name)
{
    for (int i = 0; i < d->count; ++i) {
        if (strcmp(d->blocks[i].name, name) == 0) {
            return &d->blocks[i];
        }
    }
    fprintf(stderr, "DCM block '%s' missing\n", name);
    return NULL;
}

/* ---- CDFX through libxml2 ---------------------------------------------- */

static xmlNode *xml_child(const xmlNode *n, const char *name)
{
    for (xmlNode *c = n ? n->children : NULL; c; c = c->next) {
        if (c->type == XML_ELEMENT_NODE && strcmp((const char *)c->name, name) == 0) {
            return c;
        }
    }
    return NULL;
}

static int xml_count(const xmlNode *n, const char *name)
{
    int k = 0;
    for (xmlNode *c = n ? n->children : NULL; c; c = c->next) {
        k += c->type == XML_ELEMENT_NODE && strcmp((const char *)c->name, name) == 0;
    }
    return k;
}

/// Text of the child element `name` ("" when absent), in a static buffer per call slot.
static const char *xml_text_of(const xmlNode *n, const char *name, char *buf, size_t size)
{
    xmlNode *c = xml_child(n, name);
    xmlChar *s = c ? xmlNodeGetContent(c) : NULL;
    snprintf(buf, size, "%s", s ? (const char *)s : "");
    xmlFree(s);
    return buf;
}

/// The numbers of the V children of `n` (SW-VALUES-PHYS or VG).
static int xml_values(const xmlNode *n, double *out, int cap)
{
    int k = 0;
    for (xmlNode *c = n ? n->children : NULL; c; c = c->next) {
        if (c->type == XML_ELEMENT_NODE && strcmp((const char *)c->name, "V") == 0) {
            xmlChar *s = xmlNodeGetContent(c);
            char *end;
            double v = strtod((const char *)s, &end);
            if (k < cap) {
                out[k] = *end == '\0' ? v : NAN;
            }
            ++k;
            xmlFree(s);
        }
    }
    return k;
}

/// The SW-INSTANCE of the tree named `name`, or NULL.
static xmlNode *cdfx_instance(xmlNode *tree, const char *name)
{
    char buf[256];
    for (xmlNode *c = tree ? tree->children : NULL; c; c = c->next) {
        if (c->type == XML_ELEMENT_NODE && strcmp((const char *)c->name, "SW-INSTANCE") == 0 &&
            strcmp(xml_text_of(c, "SHORT-NAME", buf, sizeof buf), name) == 0) {
            return c;
        }
    }
    fprintf(stderr, "CDFX instance '%s' missing\n", name);
    return NULL;
}

#endif
