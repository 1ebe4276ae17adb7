/* The scenario file, parsed once (cb_scenario.h). */
#include "port/hil/cb_scenario.h"

#include <cjson/cJSON.h>
#include <stdio.h>
#include <string.h>

static char s_text[CB_SCENARIO_MAX_BYTES + 1]; /* static: no heap under firmware/ */

cb_status_t cb_scenario_from_text(cb_scenario_t *s, const char *text, const char *path, char *err,
                                  int err_len)
{
    s->root = NULL;
    s->path = path;
    cJSON *root = text != NULL ? cJSON_Parse(text) : NULL;
    if (!cJSON_IsObject(root)) {
        snprintf(err, (size_t)err_len, "%s: not a JSON object (near '%.20s')",
                 path ? path : "scenario",
                 root == NULL && cJSON_GetErrorPtr() ? cJSON_GetErrorPtr() : "?");
        cJSON_Delete(root);
        return CB_ERR_ARG;
    }
    s->root = root;
    return CB_OK;
}

cb_status_t cb_scenario_open(cb_scenario_t *s, const char *path, char *err, int err_len)
{
    s->root = NULL;
    s->path = path;
    if (path == NULL) {
        return CB_OK;
    }
    FILE *fp = fopen(path, "rb");
    if (fp == NULL) {
        snprintf(err, (size_t)err_len, "cannot read %s", path);
        return CB_ERR_IO;
    }
    const size_t n = fread(s_text, 1, sizeof s_text - 1, fp);
    fclose(fp);
    if (n == sizeof s_text - 1) {
        snprintf(err, (size_t)err_len, "%s is larger than %zu bytes", path, sizeof s_text - 2);
        return CB_ERR_RANGE;
    }
    s_text[n] = '\0';
    return cb_scenario_from_text(s, s_text, path, err, err_len);
}

void cb_scenario_close(cb_scenario_t *s)
{
    cJSON_Delete(s->root);
    s->root = NULL;
}

const struct cJSON *cb_scenario_get(const cb_scenario_t *s, const char *key)
{
    return s->root != NULL ? cJSON_GetObjectItemCaseSensitive(s->root, key) : NULL;
}
