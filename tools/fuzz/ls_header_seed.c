/* Writes the lockstep segment exactly as the emulator creates it (cb_ls_create) to a file:
 * the real seed of the lockstep_hdr fuzz target (tools/fuzz/seed_corpus.py).
 *     ls_header_seed OUT_FILE */
#include <stdio.h>
#include <unistd.h>

#include "port/hil/cb_lockstep.h"

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: ls_header_seed OUT_FILE\n");
        return 2;
    }
    char name[64];
    snprintf(name, sizeof name, "/cb_fuzz_seed_%d", (int)getpid());
    cb_ls_t ls;
    if (cb_ls_create(&ls, name) != CB_OK) {
        fprintf(stderr, "ls_header_seed: cb_ls_create(%s) failed\n", name);
        return 1;
    }
    FILE *f = fopen(argv[1], "wb");
    const int ok = f != NULL && fwrite(ls.shm, sizeof *ls.shm, 1, f) == 1;
    if (f != NULL) {
        fclose(f);
    }
    cb_ls_close(&ls);
    return ok ? 0 : 1;
}
