/* number.c - the strict parsers of numbers and names that every command line and the API use:
 * the whole text must be the value, and a real must be finite. */
#include "contract.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

int demq_parse_real(const char *text, double *out)
{
    char *end;
    errno = 0;
    double x = strtod(text, &end);
    if (end == text || *end || isspace((unsigned char)text[0]))
        return -EINVAL;
    if (!isfinite(x) || (errno == ERANGE && fabs(x) > 1.0))
        return -EDOM;
    *out = x;
    return 0;
}

int demq_parse_u64(const char *text, uint64_t *out)
{
    if (text[0] < '0' || text[0] > '9')
        return -EINVAL;
    char *end;
    errno = 0;
    unsigned long long v = strtoull(text, &end, 10);
    if (*end || errno)
        return -EINVAL;
    *out = (uint64_t)v;
    return 0;
}

int demq_is_valid_name(const char *s)
{
    size_t len = strlen(s);
    return len > 0 && len <= 100 && strcmp(s, ".") && strcmp(s, "..") &&
           strspn(s, "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-") == len;
}
