/* Minimal JSON reader, see jsonl.h. */
#include "jsonl.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    js_doc_t *d;
    const char *p;
} js_parser_t;

static void ws(js_parser_t *ps)
{
    while (*ps->p == ' ' || *ps->p == '\t' || *ps->p == '\n' || *ps->p == '\r') {
        ++ps->p;
    }
}

static int new_node(js_parser_t *ps, js_type_t t)
{
    if (ps->d->n_nodes >= JS_MAX_NODES) {
        ps->d->err = "too many nodes";
        return -1;
    }
    int i = ps->d->n_nodes++;
    js_node_t *n = &ps->d->nodes[i];
    memset(n, 0, sizeof *n);
    n->type = t;
    n->first_child = n->next = -1;
    return i;
}

static const char *parse_str(js_parser_t *ps)
{
    if (*ps->p != '"') {
        ps->d->err = "expected string";
        return NULL;
    }
    ++ps->p;
    char *out = ps->d->strbuf + ps->d->n_str;
    size_t n = 0, cap = JS_MAX_STR - ps->d->n_str;
    if (cap == 0) { /* not even room for the terminator */
        ps->d->err = "string pool full";
        return NULL;
    }
    while (*ps->p && *ps->p != '"') {
        char c = *ps->p++;
        if (c == '\\') {
            if (*ps->p == '\0') { /* a backslash ending the text escapes nothing */
                break;
            }
            char e = *ps->p++;
            c = e == 'n' ? '\n' : e == 't' ? '\t' : e;
        }
        if (n + 1 >= cap) {
            ps->d->err = "string pool full";
            return NULL;
        }
        out[n++] = c;
    }
    if (*ps->p != '"') {
        ps->d->err = "unterminated string";
        return NULL;
    }
    ++ps->p;
    out[n] = '\0';
    ps->d->n_str += n + 1;
    return out;
}

static int parse_value(js_parser_t *ps, int depth);

static int parse_container(js_parser_t *ps, int depth, int is_obj)
{
    int self = new_node(ps, is_obj ? JS_OBJ : JS_ARR);
    if (self < 0) {
        return -1;
    }
    ++ps->p;
    ws(ps);
    int last = -1;
    char close = is_obj ? '}' : ']';
    if (*ps->p == close) {
        ++ps->p;
        return self;
    }
    for (;;) {
        const char *key = NULL;
        ws(ps);
        if (is_obj) {
            key = parse_str(ps);
            if (!key) {
                return -1;
            }
            ws(ps);
            if (*ps->p != ':') {
                ps->d->err = "expected ':'";
                return -1;
            }
            ++ps->p;
        }
        int c = parse_value(ps, depth + 1);
        if (c < 0) {
            return -1;
        }
        ps->d->nodes[c].key = key;
        if (last < 0) {
            ps->d->nodes[self].first_child = c;
        } else {
            ps->d->nodes[last].next = c;
        }
        last = c;
        ps->d->nodes[self].n_children++;
        ws(ps);
        if (*ps->p == ',') {
            ++ps->p;
            continue;
        }
        if (*ps->p == close) {
            ++ps->p;
            return self;
        }
        ps->d->err = is_obj ? "expected ',' or '}'" : "expected ',' or ']'";
        return -1;
    }
}

static int parse_value(js_parser_t *ps, int depth)
{
    if (depth > 32) {
        ps->d->err = "nesting too deep";
        return -1;
    }
    ws(ps);
    char c = *ps->p;
    if (c == '{' || c == '[') {
        return parse_container(ps, depth, c == '{');
    }
    if (c == '"') {
        int i = new_node(ps, JS_STR);
        if (i < 0) {
            return -1;
        }
        const char *s = parse_str(ps);
        if (!s) {
            return -1;
        }
        ps->d->nodes[i].str = s;
        return i;
    }
    if (!strncmp(ps->p, "true", 4) || !strncmp(ps->p, "false", 5)) {
        int i = new_node(ps, JS_BOOL);
        if (i < 0) {
            return -1;
        }
        ps->d->nodes[i].num = ps->p[0] == 't';
        ps->p += ps->p[0] == 't' ? 4 : 5;
        return i;
    }
    if (!strncmp(ps->p, "null", 4)) {
        ps->p += 4;
        return new_node(ps, JS_NULL);
    }
    /* numbers; also NaN / Infinity / -Infinity so degenerate input can be probed */
    char *end = NULL;
    double v = strtod(ps->p, &end);
    if (end == ps->p) {
        ps->d->err = "unexpected character";
        return -1;
    }
    ps->p = end;
    int i = new_node(ps, JS_NUM);
    if (i >= 0) {
        ps->d->nodes[i].num = v;
    }
    return i;
}

int js_parse(js_doc_t *doc, const char *text)
{
    js_parser_t ps = {doc, text};
    doc->n_nodes = 0;
    doc->n_str = 0;
    doc->err = NULL;
    int root = parse_value(&ps, 0);
    if (root < 0) {
        return -1;
    }
    ws(&ps);
    if (*ps.p != '\0') {
        doc->err = "trailing characters";
        return -1;
    }
    return root;
}

int js_get(const js_doc_t *doc, int obj, const char *key)
{
    if (obj < 0 || doc->nodes[obj].type != JS_OBJ) {
        return -1;
    }
    for (int c = doc->nodes[obj].first_child; c >= 0; c = doc->nodes[c].next) {
        if (doc->nodes[c].key && !strcmp(doc->nodes[c].key, key)) {
            return c;
        }
    }
    return -1;
}

int js_at(const js_doc_t *doc, int arr, int i)
{
    if (arr < 0) {
        return -1;
    }
    int c = doc->nodes[arr].first_child;
    while (c >= 0 && i-- > 0) {
        c = doc->nodes[c].next;
    }
    return c;
}
