/* Event calendar: indexed binary min-heap of particles keyed by each particle's next event
 * (the earlier of its cell exit and its earliest known collision).  The per-particle sorted
 * lists of known collisions and the heap updates on the hot path are static inline in
 * calendar.h. */
#include "calendar.h"

/* binary min-heap of particles; hkey[pos] mirrors key[heap[pos]] so sifting reads one array */
void heap_up(Sim *S, int pos)
{
    int32_t it = S->heap[pos];
    double k = S->key[it];
    while (pos > 0) {
        int par = (pos - 1) >> 1;
        if (S->hkey[par] <= k) break;
        S->heap[pos] = S->heap[par]; S->hkey[pos] = S->hkey[par]; S->hpos[S->heap[pos]] = pos;
        pos = par;
    }
    S->heap[pos] = it; S->hkey[pos] = k; S->hpos[it] = pos;
}
void heap_down(Sim *S, int pos)
{
    int32_t it = S->heap[pos];
    double k = S->key[it];
    int n = S->hn;
    for (;;) {
        int l = 2 * pos + 1;
        if (l >= n) break;
        int m = (l + 1 < n && S->hkey[l + 1] < S->hkey[l]) ? l + 1 : l;
        if (!(S->hkey[m] < k)) break;
        S->heap[pos] = S->heap[m]; S->hkey[pos] = S->hkey[m]; S->hpos[S->heap[pos]] = pos;
        pos = m;
    }
    S->heap[pos] = it; S->hkey[pos] = k; S->hpos[it] = pos;
}
void heap_build(Sim *S)
{
    S->hn = S->N;
    for (int i = 0; i < S->N; i++) { S->heap[i] = i; S->hpos[i] = i; S->hkey[i] = S->key[i]; }
    for (int p = S->hn / 2 - 1; p >= 0; p--) heap_down(S, p);
}
