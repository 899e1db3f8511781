/* cycles.c - the one parser of cycle lists ("10,100-102"), used by the engine's --hires-cycles,
 * the daemon's "hires_cycles" and the client's options, so that a list one of them accepts is
 * a list all of them accept. */
#include "contract.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* a run of decimal digits at *c (no sign, no space): 0 and *c past it, or -EINVAL */
static int digits(const char **c, uint64_t *out)
{
    if (**c < '0' || **c > '9')
        return -EINVAL;
    uint64_t v = 0;
    for (; **c >= '0' && **c <= '9'; (*c)++) {
        if (v > (UINT64_MAX - 9) / 10)
            return -EINVAL;
        v = 10 * v + (uint64_t)(**c - '0');
    }
    *out = v;
    return 0;
}

static int append(uint64_t **list, size_t *n, size_t *cap, uint64_t v)
{
    if (*n == *cap) {
        size_t c = *cap ? 2 * *cap : 16;
        uint64_t *l = realloc(*list, c * sizeof *l);
        if (!l)
            return -ENOMEM;
        *list = l;
        *cap = c;
    }
    (*list)[(*n)++] = v;
    return 0;
}

static int cmp_u64(const void *a, const void *b)
{
    const uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

static int item(const char **c, uint64_t **list, size_t *n, size_t *cap, char *err, size_t n_err)
{
    uint64_t a, b;
    if (digits(c, &a)) {
        snprintf(err, n_err, "expected a cycle at '%s'", *c);
        return -EINVAL;
    }
    b = a;
    if (**c == '-') {
        (*c)++;
        if (digits(c, &b) || b < a || b - a > DEMQ_CYCLES_MAX) {
            snprintf(err, n_err, "a range is a-b with a <= b at most %d apart", DEMQ_CYCLES_MAX);
            return -EINVAL;
        }
    }
    for (uint64_t v = a;; v++) {
        if (append(list, n, cap, v))
            return -ENOMEM;
        if (v == b)
            break;
    }
    return 0;
}

int demq_cycles_parse(const char *text, uint64_t **out, size_t *n_out, char *err, size_t n_err)
{
    uint64_t *list = NULL;
    size_t n = 0, cap = 0;
    const char *c = text;
    int rc = 0;
    if (!*c) {
        snprintf(err, n_err, "an empty list");
        rc = -EINVAL;
    }
    while (!rc && *c) {
        rc = item(&c, &list, &n, &cap, err, n_err);
        if (rc || !*c)
            break;
        if (*c != ',') {
            snprintf(err, n_err, "unexpected '%c'", *c);
            rc = -EINVAL;
        } else if (!*++c) {
            snprintf(err, n_err, "a list does not end with ','");
            rc = -EINVAL;
        }
    }
    if (rc) {
        free(list);
        return rc;
    }
    qsort(list, n, sizeof *list, cmp_u64);
    size_t u = 0;
    for (size_t i = 0; i < n; i++)
        if (u == 0 || list[u - 1] != list[i])
            list[u++] = list[i];
    *out = list;
    *n_out = u;
    return 0;
}
