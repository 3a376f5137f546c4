/* GRU steps for many rows with a hidden state of a few channels, forward and backward,
 * each in one pass over the rows (see fused_gru.py).
 *
 * Row r has at each of `steps` time steps the input's share of the gates gi[r, t] (3H:
 * reset, update, candidate, bias included); its state starts at h0[r] (H). With the
 * hidden weights w (3H x H, row-major) and bias b (3H), each step is
 *   gh = w h + b,  r = sig(gi_r + gh_r),  z = sig(gi_z + gh_z),
 *   n = tanh(gi_n + r gh_n),  h' = n + z (h - n)        (torch.nn.GRU's equations)
 * and out[r, t] = h'. Rows are taken LANES at a time and transposed into lane vectors,
 * so that all arithmetic runs across rows in SIMD registers, and a block of rows goes
 * through all its time steps before the next; HIDDEN is fixed at compile time, so the
 * small matrix-vector products unroll. The forward pass keeps r, z, n and gh_n for the
 * backward pass: 4H x LANES floats per block and step. LANES is 8, one AVX2 register of
 * floats, on every CPU (fused_gru.py): with AVX2 a 16-lane vector is split into two
 * registers whose shuffles and lane inserts cost several times the arithmetic, and with
 * AVX-512 16-lane blocks measured slower too.
 */
#include <stdint.h>
#include <string.h>

#if !defined(HIDDEN) || !defined(LANES) || !defined(CHUNK_BLOCKS)
#error "compile with -DHIDDEN=<hidden size> -DLANES=<rows per block> -DCHUNK_BLOCKS=<blocks per unit of work>"
#endif
#if LANES != 8
#error "the register transposes are written for blocks of 8 rows: -DLANES=8"
#endif
#define CHUNK_ROWS (CHUNK_BLOCKS * LANES) /* whole blocks: the saved state is indexed by block */
#define H HIDDEN
#define G (3 * H)
#define SAVED (4 * H)
#define JB (G % 8 == 0 ? 8 : G % 6 == 0 ? 6 : 3) /* independent sums in step_forward: a divisor of G */
#define QUEUED 8 /* steps whose weight gradients are added at once (weight_grads) */
#define KB (H % 8 == 0 ? 8 : H % 6 == 0 ? 6 : H % 4 == 0 ? 4 : H % 2 == 0 ? 2 : 1) /* the same in step_backward, of H */

typedef float vf __attribute__((vector_size(LANES * sizeof(float))));
typedef int32_t vi __attribute__((vector_size(LANES * sizeof(float))));
typedef float vf_unaligned __attribute__((vector_size(LANES * sizeof(float)), aligned(sizeof(float))));

static inline vf splat(float x) { return (vf){0} + x; }

/* where mask (all ones or zero per lane), a, else b */
static inline vf select(vi mask, vf a, vf b) { return (vf)((mask & (vi)a) | (~mask & (vi)b)); }

/* exp(x) by x = n ln2 + f, |f| <= ln2 / 2, and a degree-7 Taylor polynomial for e^f
 * (truncation error below 1e-8, under float rounding). Arguments are clamped to the
 * float range; NaN fails both comparisons, passes the clamp and comes out NaN. */
static inline vf exp_lanes(vf x)
{
    const float ln2_hi = 0.693145751953125f, ln2_lo = 1.42860682030941723e-6f;
    x = select(x < -87.0f, splat(-87.0f), x);
    x = select(x > 88.0f, splat(88.0f), x);
    const float round = 12582912.0f; /* 1.5 * 2^23: adding and subtracting it rounds to an integer */
    vf n = (x * 1.44269504088896341f + round) - round;
    vf f = (x - n * ln2_hi) - n * ln2_lo;
    vf p = 1.0f + f * (1.0f + f * (1.0f / 2 + f * (1.0f / 6 + f * (1.0f / 24 + f * (1.0f / 120 + f * (1.0f / 720 + f * (1.0f / 5040)))))));
    vi bits = (__builtin_convertvector(n, vi) + 127) << 23;
    return p * (vf)bits;
}

static inline vf sigmoid(vf x) { return 1.0f / (1.0f + exp_lanes(-x)); }

/* m[i] = column i of the LANES x LANES matrix whose rows were m[0..LANES-1]: one round
 * per bit of the row index, each swapping that bit with the same bit of the lane index. */
#define ROUNDS 3
static const vi low[ROUNDS] = {{0, 1, 2, 3, 8, 9, 10, 11}, {0, 1, 8, 9, 4, 5, 12, 13}, {0, 8, 2, 10, 4, 12, 6, 14}};
static const vi high[ROUNDS] = {{4, 5, 6, 7, 12, 13, 14, 15}, {2, 3, 10, 11, 6, 7, 14, 15}, {1, 9, 3, 11, 5, 13, 7, 15}};
static inline void transpose(vf *m)
{
    for (int round = 0, bit = LANES / 2; round < ROUNDS; round++, bit /= 2)
        for (int i = 0; i < LANES; i++)
            if (!(i & bit)) {
                vf a = m[i], c = m[i + bit];
                m[i] = __builtin_shuffle(a, c, low[round]);
                m[i + bit] = __builtin_shuffle(a, c, high[round]);
            }
}

/* Rows [r0, r0 + count) of a strided (rows, width) array as width lane vectors,
 * missing lanes 0, and back. Whole blocks move LANES channels at a time as row vectors
 * and one transpose in registers; the rest goes through a scratch array in memory,
 * written a float at a time and read as whole vectors (inserting the floats into a
 * vector register one by one chains each insert to the last). */
static inline void load_block(const float *src, int64_t stride, int64_t r0, int count, int width, vf *block)
{
    int c = 0;
    if (count == LANES)
        for (; c + LANES <= width; c += LANES) {
            for (int l = 0; l < LANES; l++)
                block[c + l] = *(const vf_unaligned *)(src + (r0 + l) * stride + c);
            transpose(block + c);
        }
    if (c == width)
        return;
    float lanes[width - c][LANES] __attribute__((aligned(sizeof(vf))));
    for (int l = 0; l < LANES; l++)
        for (int k = c; k < width; k++)
            lanes[k - c][l] = l < count ? src[(r0 + l) * stride + k] : 0.0f;
    memcpy(block + c, lanes, sizeof lanes);
}

static inline void store_block(const vf *block, int64_t r0, int count, int width, int64_t stride, float *dst)
{
    int c = 0;
    if (count == LANES)
        for (; c + LANES <= width; c += LANES) {
            vf rows[LANES];
            memcpy(rows, block + c, sizeof rows);
            transpose(rows);
            for (int l = 0; l < LANES; l++)
                *(vf_unaligned *)(dst + (r0 + l) * stride + c) = rows[l];
        }
    for (int l = 0; l < count; l++)
        for (int k = c; k < width; k++)
            dst[(r0 + l) * stride + k] = block[k][l];
}

/* One step of a block: the state hb (H lane vectors) from the input's gate share gib
 * (3H), in place; what the backward pass needs goes to keep (SAVED vectors) unless NULL. */
static inline void step_forward(const vf *gib, vf *hb, const float *w, const float *b, vf_unaligned *keep)
{
    vf gh[G];
    /* JB gate rows at a time, each its own chain over k: one chain alone waits on its
     * add's latency at every k (4 x slower at H = 32); the sums' order is unchanged. */
    for (int j0 = 0; j0 < G; j0 += JB) {
        vf acc[JB];
        for (int i = 0; i < JB; i++)
            acc[i] = splat(b[j0 + i]);
        for (int k = 0; k < H; k++)
            for (int i = 0; i < JB; i++)
                acc[i] += w[(j0 + i) * H + k] * hb[k];
        for (int i = 0; i < JB; i++)
            gh[j0 + i] = acc[i];
    }
    for (int k = 0; k < H; k++) {
        vf r = sigmoid(gib[k] + gh[k]);
        vf z = sigmoid(gib[H + k] + gh[H + k]);
        vf n = 2.0f * sigmoid(2.0f * (gib[2 * H + k] + r * gh[2 * H + k])) - 1.0f;
        hb[k] = n + z * (hb[k] - n);
        if (keep) {
            keep[k] = r;
            keep[H + k] = z;
            keep[2 * H + k] = n;
            keep[3 * H + k] = gh[2 * H + k];
        }
    }
}

/* The weights' gradients, per lane: each step's products are queued and added QUEUED
 * steps at a time, so that dw_lanes (G x H vectors: 96 KB at H = 32, beyond the L1
 * cache) is read and written once per QUEUED steps, not at every one. The sums run in
 * the steps' order all the same. */
typedef struct {
    vf dw_lanes[G][H], db_lanes[G];
    vf dgh[QUEUED][G], hb[QUEUED][H];
    int queued;
} weight_grads;

static void grads_clear(weight_grads *wg)
{
    for (int j = 0; j < G; j++) {
        wg->db_lanes[j] = splat(0.0f);
        for (int k = 0; k < H; k++)
            wg->dw_lanes[j][k] = splat(0.0f);
    }
    wg->queued = 0;
}

static void grads_add_queued(weight_grads *wg)
{
    for (int j = 0; j < G; j++) {
        for (int k0 = 0; k0 < H; k0 += KB) {
            vf acc[KB];
            for (int i = 0; i < KB; i++)
                acc[i] = wg->dw_lanes[j][k0 + i];
            for (int q = 0; q < wg->queued; q++)
                for (int i = 0; i < KB; i++)
                    acc[i] += wg->dgh[q][j] * wg->hb[q][k0 + i];
            for (int i = 0; i < KB; i++)
                wg->dw_lanes[j][k0 + i] = acc[i];
        }
        for (int q = 0; q < wg->queued; q++)
            wg->db_lanes[j] += wg->dgh[q][j];
    }
    wg->queued = 0;
}

/* The lanes' sums, into dw (3H x H) and db (3H). */
static void grads_sum(weight_grads *wg, float *dw, float *db)
{
    grads_add_queued(wg);
    for (int j = 0; j < G; j++) {
        db[j] = 0.0f;
        for (int k = 0; k < H; k++)
            dw[j * H + k] = 0.0f;
        for (int l = 0; l < LANES; l++) {
            db[j] += wg->db_lanes[j][l];
            for (int k = 0; k < H; k++)
                dw[j * H + k] += wg->dw_lanes[j][k][l];
        }
    }
}

/* The step's backward pass: from the gradient of its output g (H) and its input state hb,
 * the gradient of the gate share dgib (3H) and, in dhb (H), of the input state; the
 * weights' gradients go to wg. */
static inline void step_backward(const vf *g, const vf *hb, const vf_unaligned *keep, const float *w, vf *dgib,
                                 vf *dhb, weight_grads *wg)
{
    vf *dgh = wg->dgh[wg->queued];
    for (int k = 0; k < H; k++) {
        vf r = keep[k], z = keep[H + k], n = keep[2 * H + k], ghn = keep[3 * H + k];
        vf da = g[k] * (1.0f - z) * (1.0f - n * n);
        dgh[k] = dgib[k] = da * ghn * r * (1.0f - r);
        dgh[H + k] = dgib[H + k] = g[k] * (hb[k] - n) * z * (1.0f - z);
        dgib[2 * H + k] = da;
        dgh[2 * H + k] = da * r;
        dhb[k] = g[k] * z;
        wg->hb[wg->queued][k] = hb[k];
    }
    for (int k0 = 0; k0 < H; k0 += KB) { /* KB state channels at a time, in registers (JB's reason) */
        vf acc[KB];
        for (int i = 0; i < KB; i++)
            acc[i] = dhb[k0 + i];
        for (int j = 0; j < G; j++)
            for (int i = 0; i < KB; i++)
                acc[i] += dgh[j] * w[j * H + k0 + i];
        for (int i = 0; i < KB; i++)
            dhb[k0 + i] = acc[i];
    }
    if (++wg->queued == QUEUED)
        grads_add_queued(wg);
}

static inline vf_unaligned *kept(float *saved, int64_t index) { return (vf_unaligned *)(saved + index * SAVED * LANES); }

/* The kernels below split their rows into units that share nothing they write (chunks
 * of CHUNK_ROWS rows; on graphs, whole graphs, whose nodes only their own edges
 * touch) and run the units on `threads` threads of the OpenMP runtime the kernel is
 * linked to, torch's own (fused_gru.py), when it is built with OpenMP; else one after
 * another. Each unit accumulates its own weight gradients, added up in unit order
 * afterwards: every result is the same for any number of threads. */
#define UNIT_GRADS (G * H + G) /* dw, then db */

static void add_unit_grads(int64_t units, const float *unit_grads, float *dw, float *db)
{
    memset(dw, 0, sizeof(float) * G * H);
    memset(db, 0, sizeof(float) * G);
    for (int64_t u = 0; u < units; u++) {
        const float *grads = unit_grads + u * UNIT_GRADS;
        for (int i = 0; i < G * H; i++)
            dw[i] += grads[i];
        for (int j = 0; j < G; j++)
            db[j] += grads[G * H + j];
    }
}

static inline int64_t ceil_div(int64_t n, int64_t size) { return (n + size - 1) / size; }

static inline int64_t chunk_end(int64_t u, int64_t rows) { return (u + 1) * CHUNK_ROWS < rows ? (u + 1) * CHUNK_ROWS : rows; }

/* gi (rows, steps, 3H), h0 (rows, H), out (rows, steps, H); saved: NULL (no backward
 * pass to come) or ceil(rows / LANES) * steps * SAVED * LANES floats. */
void gru_forward(int64_t threads, int64_t rows, int64_t steps, const float *gi, const float *h0, const float *w,
                 const float *b, float *out, float *saved)
{
    const int64_t units = ceil_div(rows, CHUNK_ROWS);
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1 && units > 1)
    for (int64_t u = 0; u < units; u++) {
        vf hb[H], gib[G];
        const int64_t end = chunk_end(u, rows);
        for (int64_t r0 = u * CHUNK_ROWS; r0 < end; r0 += LANES) {
            int count = end - r0 < LANES ? (int)(end - r0) : LANES;
            load_block(h0, H, r0, count, H, hb);
            for (int64_t t = 0; t < steps; t++) {
                load_block(gi + t * G, steps * G, r0, count, G, gib);
                step_forward(gib, hb, w, b, saved ? kept(saved, (r0 / LANES) * steps + t) : 0);
                store_block(hb, r0, count, H, steps * H, out + t * H);
            }
        }
    }
}

/* Gradients from the outputs', grad (rows, steps, H): dgi (rows, steps, 3H) and dh0
 * (rows, H) per row, dw (3H x H) and db (3H) summed over rows and steps. h0 and out are
 * the forward pass's, saved what it kept; unit_grads: scratch of ceil_div(rows, CHUNK_ROWS) *
 * UNIT_GRADS floats. */
void gru_backward(int64_t threads, int64_t rows, int64_t steps, const float *grad, const float *h0, const float *out,
                  const float *w, float *saved, float *dgi, float *dh0, float *dw, float *db, float *unit_grads)
{
    const int64_t units = ceil_div(rows, CHUNK_ROWS);
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1 && units > 1)
    for (int64_t u = 0; u < units; u++) {
        vf g[H], hb[H], dgib[G], dhb[H];
        weight_grads wg;
        grads_clear(&wg);
        const int64_t end = chunk_end(u, rows);
        for (int64_t r0 = u * CHUNK_ROWS; r0 < end; r0 += LANES) {
            int count = end - r0 < LANES ? (int)(end - r0) : LANES;
            for (int k = 0; k < H; k++)
                dhb[k] = splat(0.0f); /* the state's gradient from later steps */
            for (int64_t t = steps - 1; t >= 0; t--) {
                load_block(grad + t * H, steps * H, r0, count, H, g); /* missing lanes have zero gradient */
                for (int k = 0; k < H; k++)
                    g[k] += dhb[k];
                if (t > 0)
                    load_block(out + (t - 1) * H, steps * H, r0, count, H, hb);
                else
                    load_block(h0, H, r0, count, H, hb);
                step_backward(g, hb, kept(saved, (r0 / LANES) * steps + t), w, dgib, dhb, &wg);
                store_block(dgib, r0, count, G, steps * G, dgi + t * G);
            }
            store_block(dhb, r0, count, H, H, dh0);
        }
        float *grads = unit_grads + u * UNIT_GRADS;
        grads_sum(&wg, grads, grads + G * H);
    }
    add_unit_grads(units, unit_grads, dw, db);
}

/* One step on the directed edges of `graphs` graphs of `nodes` nodes and `edges` edges
 * (senders[e] -> receivers[e]), rows graph-major: the gate share of edge e is its own,
 * edge_gates (rows, 3H), plus its sender's and its receiver's, ends (graphs, nodes, 2,
 * 3H) channels 0 and 1; out (rows, H) the new states and summed (graphs, nodes, H (1 +
 * frames)) their sums at the receivers: the states, then with frame (rows, frames) the
 * states times each of its columns, channel k's products at H + k frames + f (Piers'
 * frame products, piers.py). One pass for what would be a gather, an add, the step and a
 * scatter (and a product and a second scatter). Each graph's edges start a block of
 * their own; saved: NULL or graphs * ceil(edges / LANES) * SAVED * LANES floats. */
void gru_edge_forward(int64_t threads, int64_t graphs, int64_t edges, int64_t nodes, int64_t frames,
                      const int64_t *senders, const int64_t *receivers, const float *edge_gates, const float *ends,
                      const float *h, const float *w, const float *b, const float *frame, float *out, float *summed,
                      float *saved)
{
    const int64_t blocks = ceil_div(edges, LANES), width = H * (1 + frames);
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1 && graphs > 1)
    for (int64_t graph = 0; graph < graphs; graph++) {
        vf hb[H], gib[G];
        float rows_gates[LANES * G];
        const float *graph_ends = ends + graph * nodes * 2 * G;
        float *graph_summed = summed + graph * nodes * width;
        memset(graph_summed, 0, sizeof(float) * nodes * width);
        for (int64_t e0 = 0; e0 < edges; e0 += LANES) {
            const int64_t r0 = graph * edges + e0;
            int count = edges - e0 < LANES ? (int)(edges - e0) : LANES;
            load_block(h, H, r0, count, H, hb);
            /* the gate shares summed row by row (contiguous, vectorised), then transposed once */
            for (int l = 0; l < count; l++) {
                const float *own = edge_gates + (r0 + l) * G, *sender = graph_ends + senders[e0 + l] * 2 * G;
                const float *receiver = graph_ends + (receivers[e0 + l] * 2 + 1) * G;
                for (int c = 0; c < G; c++)
                    rows_gates[l * G + c] = own[c] + sender[c] + receiver[c];
            }
            load_block(rows_gates, G, 0, count, G, gib);
            step_forward(gib, hb, w, b, saved ? kept(saved, graph * blocks + e0 / LANES) : 0);
            store_block(hb, r0, count, H, H, out);
            for (int l = 0; l < count; l++) {
                float *at = graph_summed + receivers[e0 + l] * width;
                const float *state = out + (r0 + l) * H, *columns = frames ? frame + (r0 + l) * frames : 0;
                for (int k = 0; k < H; k++)
                    at[k] += state[k];
                for (int k = 0; k < H; k++)
                    for (int f = 0; f < frames; f++)
                        at[H + k * frames + f] += state[k] * columns[f];
            }
        }
    }
}

/* Its backward pass, from the gradients of out (grad) and of summed (grad_summed):
 * d_edge_gates (rows, 3H), d_ends (graphs, nodes, 2, 3H), dh (rows, H), dw and db (frame's
 * gradient, where wanted, is fused_gru.py's: the kernel's callers pass data there). The
 * units of work are runs of whole graphs of CHUNK_BLOCKS blocks or more: a unit's
 * weight gradients cost as much to clear and sum as a few blocks' to compute, which a
 * unit per graph paid for every small graph (a beam's 20 edges: 3 blocks). unit_grads:
 * scratch of edge_units(graphs, edges) * UNIT_GRADS floats. */
static inline int64_t graphs_per_unit(int64_t edges) { return ceil_div(CHUNK_BLOCKS, ceil_div(edges, LANES)); }

int64_t edge_units(int64_t graphs, int64_t edges) { return ceil_div(graphs, graphs_per_unit(edges)); }

void gru_edge_backward(int64_t threads, int64_t graphs, int64_t edges, int64_t nodes, int64_t frames,
                       const int64_t *senders, const int64_t *receivers, const float *grad, const float *grad_summed,
                       const float *h, const float *w, const float *frame, float *saved, float *d_edge_gates,
                       float *d_ends, float *dh, float *dw, float *db, float *unit_grads)
{
    const int64_t blocks = ceil_div(edges, LANES), per_unit = graphs_per_unit(edges), width = H * (1 + frames);
    const int64_t units = edge_units(graphs, edges);
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1 && units > 1)
    for (int64_t u = 0; u < units; u++) {
        vf g[H], hb[H], dgib[G], dhb[H];
        weight_grads wg;
        float rows_grad[LANES * H];
        grads_clear(&wg);
        const int64_t last = (u + 1) * per_unit < graphs ? (u + 1) * per_unit : graphs;
        for (int64_t graph = u * per_unit; graph < last; graph++) {
            const float *graph_grad_summed = grad_summed + graph * nodes * width;
            float *graph_d_ends = d_ends + graph * nodes * 2 * G;
            memset(graph_d_ends, 0, sizeof(float) * nodes * 2 * G);
            for (int64_t e0 = 0; e0 < edges; e0 += LANES) {
                const int64_t r0 = graph * edges + e0;
                int count = edges - e0 < LANES ? (int)(edges - e0) : LANES;
                for (int l = 0; l < count; l++) {
                    const float *own = grad + (r0 + l) * H, *at = graph_grad_summed + receivers[e0 + l] * width;
                    const float *columns = frames ? frame + (r0 + l) * frames : 0;
                    for (int k = 0; k < H; k++) {
                        float sum = own[k] + at[k];
                        for (int f = 0; f < frames; f++)
                            sum += at[H + k * frames + f] * columns[f];
                        rows_grad[l * H + k] = sum;
                    }
                }
                load_block(rows_grad, H, 0, count, H, g);
                load_block(h, H, r0, count, H, hb);
                step_backward(g, hb, kept(saved, graph * blocks + e0 / LANES), w, dgib, dhb, &wg);
                store_block(dgib, r0, count, G, G, d_edge_gates);
                store_block(dhb, r0, count, H, H, dh);
                for (int l = 0; l < count; l++) {
                    const float *share = d_edge_gates + (r0 + l) * G;
                    float *sender = graph_d_ends + senders[e0 + l] * 2 * G;
                    float *receiver = graph_d_ends + (receivers[e0 + l] * 2 + 1) * G;
                    for (int c = 0; c < G; c++) {
                        sender[c] += share[c];
                        receiver[c] += share[c];
                    }
                }
            }
        }
        float *grads = unit_grads + u * UNIT_GRADS;
        grads_sum(&wg, grads, grads + G * H);
    }
    add_unit_grads(units, unit_grads, dw, db);
}
