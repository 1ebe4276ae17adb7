/**
 * @file fuzz_wbc_probe_json.c
 * @brief libFuzzer: wbc_probe's JSON reader (tools/wbc_probe/jsonl.c), one request line as
 *        the probe reads it. Properties: a parse either fails with a reason or gives a tree
 *        whose indices are all inside the pool, whose child lists are as long as they say,
 *        and whose strings and keys are terminated inside the string pool; the lookups the
 *        probe does (js_get / js_at) stay inside it.
 */
#include "fuzz_common.h"
#include "jsonl.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static js_doc_t g_doc;

static void check_str(const char *s, const char *what)
{
    FUZZ_CHECK(s >= g_doc.strbuf && s < g_doc.strbuf + g_doc.n_str, "%s outside the pool", what);
    FUZZ_CHECK(memchr(s, '\0', (size_t)(g_doc.strbuf + g_doc.n_str - s)) != NULL,
               "%s not terminated in the pool", what);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *line = malloc(size + 1);
    memcpy(line, data, size);
    line[size] = '\0';
    const int root = js_parse(&g_doc, line);
    free(line);
    FUZZ_CHECK(g_doc.n_nodes >= 0 && g_doc.n_nodes <= JS_MAX_NODES && g_doc.n_str <= JS_MAX_STR,
               "pool counters");
    if (root < 0) {
        FUZZ_CHECK(g_doc.err != NULL, "failure without a reason");
        return 0;
    }
    FUZZ_CHECK(g_doc.err == NULL && root < g_doc.n_nodes, "root %d", root);
    for (int i = 0; i < g_doc.n_nodes; ++i) {
        const js_node_t *n = &g_doc.nodes[i];
        FUZZ_CHECK(n->first_child >= -1 && n->first_child < g_doc.n_nodes && n->next >= -1 &&
                       n->next < g_doc.n_nodes,
                   "node %d links", i);
        int k = 0;
        for (int c = n->first_child; c >= 0; c = g_doc.nodes[c].next) {
            FUZZ_CHECK(++k <= g_doc.n_nodes, "node %d: child list loops", i);
            FUZZ_CHECK(c > i, "node %d: child %d before its parent", i, c);
            if (n->type == JS_OBJ) {
                FUZZ_CHECK(g_doc.nodes[c].key != NULL, "object member without a key");
            }
            FUZZ_CHECK(js_at(&g_doc, i, k - 1) == c, "js_at");
        }
        FUZZ_CHECK(k == n->n_children && (n->type == JS_OBJ || n->type == JS_ARR || k == 0),
                   "node %d: %d children, says %d", i, k, n->n_children);
        if (n->type == JS_STR) {
            check_str(n->str, "string");
        }
        if (n->key != NULL) {
            check_str(n->key, "key");
            if (n->type == JS_OBJ || n->type == JS_ARR) {
                (void)js_get(&g_doc, i, n->key);
            }
        }
    }
    /* the probe's own lookups (tools/wbc_probe/wbc_probe.c) */
    static const char *const keys[] = {
        "q",     "dq",       "gyro",          "accel", "quat",  "omega",  "mode", "com_target",
        "gains", "contacts", "joints_active", "flags", "tasks", "target", "ff"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; ++i) {
        const int v = js_get(&g_doc, root, keys[i]);
        FUZZ_CHECK(v >= -1 && v < g_doc.n_nodes, "js_get");
        for (int k = 0; v >= 0 && k < 40; ++k) {
            FUZZ_CHECK(js_at(&g_doc, v, k) < g_doc.n_nodes, "js_at");
        }
    }
    FUZZ_CHECK(js_get(&g_doc, -1, "q") == -1 && js_at(&g_doc, -1, 0) == -1, "bad index");
    return 0;
}
