/* The error path of a refused field (see params.h). */
#include "botlab/params.h"

#include <stddef.h>

botlab_status_t botlab_field_path_set(botlab_field_path_t *where, botlab_status_t st, const char *name)
{
    if (where == NULL) {
        return st;
    }
    size_t n = 0;
    if (name != NULL) {
        while (name[n] != '\0' && n + 1 < BOTLAB_FIELD_PATH_CAPACITY) {
            where->path[n] = name[n];
            n++;
        }
    }
    where->path[n] = '\0';
    return st;
}

botlab_status_t botlab_field_path_prefix(botlab_field_path_t *where, botlab_status_t st, const char *name)
{
    if (where == NULL || st == BOTLAB_OK || name == NULL) {
        return st;
    }
    const size_t last = BOTLAB_FIELD_PATH_CAPACITY - 1; /* room for the end */
    size_t len = 0;
    while (where->path[len] != '\0') {
        len++;
    }
    size_t shift = 0; /* strlen(name) + 1 for the '.' */
    while (name[shift] != '\0') {
        shift++;
    }
    shift++;
    const size_t total = (len + shift < last) ? len + shift : last;
    /* the inner path moves right by `shift` (from the back: it overlaps), cut at `last` */
    for (size_t i = total; i > shift; i--) {
        where->path[i - 1] = where->path[i - 1 - shift];
    }
    for (size_t i = 0; i + 1 < shift && i < total; i++) {
        where->path[i] = name[i];
    }
    if (shift - 1 < total) {
        where->path[shift - 1] = '.';
    }
    where->path[total] = '\0';
    return st;
}
