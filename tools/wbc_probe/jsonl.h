/**
 * @file jsonl.h
 * @brief Minimal JSON reader for wbc_probe (host tool): parses one document into a fixed pool
 *        of nodes (objects, arrays, numbers, strings, true/false/null). No escapes beyond
 *        \" \\ \/ \n \t (enough for the probe's keys).
 */
#ifndef JSONL_H
#define JSONL_H

#include <stddef.h>

typedef enum { JS_NULL, JS_BOOL, JS_NUM, JS_STR, JS_ARR, JS_OBJ } js_type_t;

typedef struct {
    js_type_t type;
    double num;      /**< number, or 0/1 for booleans */
    const char *str; /**< string value (in the pool) */
    const char *key; /**< key when the node is an object member */
    int first_child; /**< index or -1 */
    int next;        /**< next sibling or -1 */
    int n_children;
} js_node_t;

#define JS_MAX_NODES 4096
#define JS_MAX_STR 65536

typedef struct {
    js_node_t nodes[JS_MAX_NODES];
    int n_nodes;
    char strbuf[JS_MAX_STR];
    size_t n_str;
    const char *err; /**< NULL on success */
} js_doc_t;

/** Parses text; returns the root index or -1 (doc->err says why). */
int js_parse(js_doc_t *doc, const char *text);
/** Member `key` of object node `obj`, or -1. */
int js_get(const js_doc_t *doc, int obj, const char *key);
/** i-th child of an array / object, or -1. */
int js_at(const js_doc_t *doc, int arr, int i);

#endif
