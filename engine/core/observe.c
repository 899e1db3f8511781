/* observe.c - observables of the current state: kinetic energy, contacts, the Love-Weber
 * stress and pressure, packing fraction. One implementation, used by every command. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core_internal.h"

double dem_observe_kinetic(const struct dem_system *s)
{
    double e = 0.0;
    for (size_t i = 0; i < s->n; i++) {
        const double inertia = 0.5 * s->m[i] * s->r[i] * s->r[i];
        e += 0.5 * s->m[i] * (s->vx[i] * s->vx[i] + s->vy[i] * s->vy[i]) +
             0.5 * inertia * s->w[i] * s->w[i];
    }
    return e;
}

size_t dem_observe_n_contacts(const struct dem_system *s)
{
    size_t c = 0;
    for (size_t k = 0; k < s->nl.n_slots; k++)
        c += s->nl.is_touching[k];
    return c;
}

void dem_observe_stress(const struct dem_system *s, double out[4])
{
    const double area = s->box.lx * s->box.ly;
    double kxx = 0.0, kxy = 0.0, kyy = 0.0;
    for (size_t i = 0; i < s->n; i++) {
        kxx += s->m[i] * s->vx[i] * s->vx[i];
        kxy += s->m[i] * s->vx[i] * s->vy[i];
        kyy += s->m[i] * s->vy[i] * s->vy[i];
    }
    out[0] = (s->virial[0] + kxx) / area;
    out[1] = (s->virial[1] + kxy) / area;
    out[2] = (s->virial[2] + kxy) / area;
    out[3] = (s->virial[3] + kyy) / area;
}

double dem_observe_pressure(const struct dem_system *s)
{
    double sig[4];
    dem_observe_stress(s, sig);
    return 0.5 * (sig[0] + sig[3]);
}

double dem_observe_packing_fraction(const struct dem_system *s)
{
    double a = 0.0;
    for (size_t i = 0; i < s->n; i++)
        a += DEM_PI * s->r[i] * s->r[i];
    return a / (s->box.lx * s->box.ly);
}

int dem_observe_rattler_min_contacts(double mu)
{
    return mu > 0.0 ? 2 : 3;
}

/* Builds the contact graph as adjacency lists in both directions (CSR) so that removing a
 * rattler costs its own contacts, not a scan of the list: O(contacts) in all. */
int dem_observe_coordination(const struct dem_system *s, int min_contacts,
                             struct dem_coordination *out)
{
    return dem_observe_coordination_fixed(s, min_contacts, NULL, out);
}

int dem_observe_coordination_fixed(const struct dem_system *s, int min_contacts,
                                   const uint8_t *fixed, struct dem_coordination *out)
{
    const struct dem_neigh *nl = &s->nl;
    const size_t n = s->n;
    size_t *start = calloc(n + 1, sizeof *start);
    uint32_t *count = calloc(n, sizeof *count);
    uint8_t *gone = calloc(n, 1);
    size_t n_contacts = 0, n_fixed_pairs = 0, n_counted = n;
    for (size_t i = 0; start && count && i < n; i++)
        DEM_NL_ROW(nl, i, k)
    if (nl->is_touching[k]) {
        count[i]++;
        count[nl->j[k]]++;
        n_contacts++;
        n_fixed_pairs += fixed && fixed[i] && fixed[nl->j[k]];
    }
    uint32_t *adj = malloc((2 * n_contacts + 1) * sizeof *adj);
    uint32_t *stack = malloc((n + 1) * sizeof *stack);
    size_t *pos = malloc((n + 1) * sizeof *pos);
    size_t top = 0, kept = n, kept_contacts = n_contacts;
    int rc = DEM_ENOMEM;
    if (!start || !count || !gone || !adj || !stack || !pos)
        goto out;
    for (size_t i = 0; i < n; i++)
        start[i + 1] = start[i] + count[i];
    memcpy(pos, start, (n + 1) * sizeof *pos);
    for (size_t i = 0; i < n; i++)
        DEM_NL_ROW(nl, i, k)
    if (nl->is_touching[k]) {
        adj[pos[i]++] = nl->j[k];
        adj[pos[nl->j[k]]++] = (uint32_t)i;
    }

    /* remove rattlers until every remaining disk has enough contacts among the remaining */
    for (size_t i = 0; fixed && i < n; i++)
        n_counted -= fixed[i] != 0;
    kept = n_counted;
    for (size_t i = 0; i < n; i++)
        if (count[i] < (uint32_t)min_contacts && !(fixed && fixed[i])) {
            gone[i] = 1;
            stack[top++] = (uint32_t)i;
        }
    while (top > 0) {
        const uint32_t i = stack[--top];
        kept--;
        for (size_t a = start[i]; a < start[i + 1]; a++) {
            const uint32_t p = adj[a];
            if (gone[p] == 2)
                continue; /* that contact went with p */
            kept_contacts--;
            if (!gone[p] && --count[p] < (uint32_t)min_contacts && !(fixed && fixed[p])) {
                gone[p] = 1;
                stack[top++] = p;
            }
        }
        gone[i] = 2; /* removed, with all its contacts */
    }
    size_t ends = 0; /* contact ends on kept counted disks */
    for (size_t i = 0; i < n; i++)
        if (!gone[i] && !(fixed && fixed[i]))
            ends += count[i];
    out->n_contacts = n_contacts;
    out->n_kept = kept;
    out->n_contacts_kept = kept_contacts - n_fixed_pairs;
    out->z = kept ? (double)ends / (double)kept : 0.0;
    out->rattler_fraction = n_counted ? (double)(n_counted - kept) / (double)n_counted : 0.0;
    rc = DEM_OK;
out:
    free(start);
    free(count);
    free(gone);
    free(adj);
    free(stack);
    free(pos);
    return rc;
}
