/* The test importers' (importer.c, importer3.c) reading of a whole file: @load=FILE. */
#include <stdio.h>
#include <stdlib.h>

/* The bytes of `path` (malloc'd, *size set), or NULL. */
static char *read_file(const char *path, size_t *size) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *data = n >= 0 ? malloc((size_t)n + 1) : NULL;
    if (data && fread(data, 1, (size_t)n, f) != (size_t)n) {
        free(data);
        data = NULL;
    }
    fclose(f);
    *size = (size_t)(n < 0 ? 0 : n);
    return data;
}
