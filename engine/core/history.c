/* history.c - the tangential history keyed by particle pair (struct dem_history): what a
 * packing or a checkpoint file stores of the springs. Collected here from the list, in list
 * order; given back to a list by dem_system_setup_history() (system.c). */
#include <stdlib.h>
#include <string.h>

#include "core_internal.h"

void dem_history_release(struct dem_history *h)
{
    free(h->pair);
    free(h->spring);
    memset(h, 0, sizeof *h);
}

int dem_history_collect(const struct dem_system *s, struct dem_history *h)
{
    memset(h, 0, sizeof *h);
    const struct dem_neigh *nl = &s->nl;
    size_t m = dem_observe_n_contacts(s);
    h->pair = malloc((2 * m + 1) * sizeof *h->pair);
    h->spring = malloc((2 * m + 1) * sizeof *h->spring);
    if (!h->pair || !h->spring) {
        dem_history_release(h);
        return DEM_ENOMEM;
    }
    for (size_t i = 0; i < s->n; i++)
        DEM_NL_ROW(nl, i, k)
        {
            if (!nl->is_touching[k])
                continue;
            h->pair[2 * h->n] = (uint32_t)i;
            h->pair[2 * h->n + 1] = nl->j[k];
            h->spring[2 * h->n] = nl->sx[k];
            h->spring[2 * h->n + 1] = nl->sy[k];
            h->n++;
        }
    return DEM_OK;
}
