/* Entry point of the core's host tests: `rt_tests VECTORS_FILE`. Exit status 0 = all pass. */
#include <stdlib.h>
#include <string.h>

#include "rt_test.h"

int rt_test_failures = 0;
int rt_test_checks = 0;

int rt_hex(const char *hex, unsigned char *out, int max)
{
    int n = 0;
    size_t len = strlen(hex), i;
    if (len % 2 != 0) {
        return -1;
    }
    for (i = 0; i < len; i += 2) {
        unsigned int b;
        if (n >= max || sscanf(hex + i, "%2x", &b) != 1) {
            return -1;
        }
        out[n++] = (unsigned char)b;
    }
    return n;
}

static rt_vectors_t vectors; /* large: keep it off the stack */

static int read_vectors(const char *path, rt_vectors_t *v)
{
    char buf[4096];
    FILE *f = fopen(path, "r");
    if (!f) {
        perror(path);
        return -1;
    }
    v->n = 0;
    while (fgets(buf, sizeof buf, f)) {
        char *tok;
        rt_vec_line_t *line;
        if (buf[0] == '#' || buf[0] == '\n' || buf[0] == '\0') {
            continue;
        }
        if (v->n >= RT_VEC_MAX_LINES) {
            fprintf(stderr, "%s: more than %d vectors\n", path, RT_VEC_MAX_LINES);
            fclose(f);
            return -1;
        }
        line = &v->line[v->n++];
        line->n = 0;
        for (tok = strtok(buf, " \t\r\n"); tok; tok = strtok(NULL, " \t\r\n")) {
            if (line->n >= RT_VEC_MAX_FIELDS || strlen(tok) >= RT_VEC_FIELD_LEN) {
                fprintf(stderr, "%s: vector line too long\n", path);
                fclose(f);
                return -1;
            }
            strcpy(line->field[line->n++], tok);
        }
    }
    fclose(f);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: %s PROTOCOL_VECTORS_FILE\n", argv[0]);
        return 2;
    }
    if (read_vectors(argv[1], &vectors) != 0) {
        return 2;
    }
    test_frame(&vectors);
    test_core(&vectors);
    printf("%d checks, %d failures (%d vectors)\n", rt_test_checks, rt_test_failures, vectors.n);
    return rt_test_failures == 0 ? 0 : 1;
}
