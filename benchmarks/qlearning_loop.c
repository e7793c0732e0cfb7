/* A plain C loop doing the Q-learning work of frozenlab's TD-control kernel, for
 * benchmarks/bench_c_loop.py: the speed a compiled kernel could reach on this machine.
 *
 * Same work, step for step: xoshiro256** seeded with the four words train() uses, ε-greedy
 * with uniform tie-breaking (one uniform for the ε test, one for the exploratory action or the
 * tie), per-episode linear ε and α, the Q-learning target with no bootstrap from a terminal
 * move, a per-episode trace (outcome, length, return) and the greedy path length after every
 * episode, re-walked only when an update may have changed the greedy action at a state on the
 * last walk (the kernel's incremental rule). Deterministic lakes only (one outcome per move).
 * Built with -O3 -march=native -ffp-contract=off (no fused multiply-add, so the floating-point
 * results are the kernel's bit for bit, which the benchmark checks).
 *
 * Input file (little-endian): int64 S, A, episodes, max_steps, start; float64 gamma, eps_start,
 * eps_end, eps_episodes, alpha_start, alpha_end, alpha_episodes; uint64 rng[4]; int64
 * next_state[S*A]; float64 reward[S*A]; int8 outcome[S*A]; uint8 valid[S*A].
 * Output file: float64 seconds; float64 Q[S*A]; int8 outcome[E]; int32 length[E];
 * float32 return[E]; int32 greedy_length[E].
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

enum { CONTINUE = 0, GOAL = 1, FAIL = 2 };

static uint64_t st[4];

static inline uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

static inline uint64_t rng_next(void) {
    uint64_t result = rotl(st[1] * 5, 7) * 9;
    uint64_t t = st[1] << 17;
    st[2] ^= st[0];
    st[3] ^= st[1];
    st[1] ^= st[2];
    st[0] ^= st[3];
    st[2] ^= t;
    st[3] = rotl(st[3], 45);
    return result;
}

static inline double rng_uniform(void) {
    return (double)(int64_t)(rng_next() >> 11) * (1.0 / 9007199254740992.0);
}

static inline int rng_below(int n) { return (int)(rng_uniform() * n); }

static int64_t S, A, E, MAX_STEPS, START;
static int64_t *next_state;
static double *reward, *Q;
static int8_t *outcome;
static uint8_t *valid;
static int64_t *path_tag;

static inline int greedy_random_tie(int64_t s) {
    const int64_t b = s * A;
    double best = -INFINITY;
    int best_a = -1, count = 0;
    for (int a = 0; a < A; a++) {
        if (valid[b + a]) {
            double q = Q[b + a];
            if (q > best) { best = q; best_a = a; count = 1; }
            else if (q == best) count++;
        }
    }
    if (count == 1) return best_a;
    int j = rng_below(count);
    for (int a = 0; a < A; a++)
        if (valid[b + a] && Q[b + a] == best) { if (j == 0) return a; j--; }
    return best_a;
}

static inline int epsilon_greedy(int64_t s, double eps) {
    if (eps > 0.0 && rng_uniform() < eps) {
        const int64_t b = s * A;
        int n = 0;
        for (int a = 0; a < A; a++) n += valid[b + a] != 0;
        int j = rng_below(n);
        for (int a = 0; a < A; a++)
            if (valid[b + a]) { if (j == 0) return a; j--; }
    }
    return greedy_random_tie(s);
}

static inline double max_valid(int64_t s) {
    const int64_t b = s * A;
    double best = -INFINITY;
    for (int a = 0; a < A; a++)
        if (valid[b + a] && Q[b + a] > best) best = Q[b + a];
    return best;
}

static inline int greedy_first(int64_t s) {
    const int64_t b = s * A;
    double best = -INFINITY;
    int best_a = 0;
    for (int a = 0; a < A; a++)
        if (valid[b + a] && Q[b + a] > best) { best = Q[b + a]; best_a = a; }
    return best_a;
}

/* Moves of the greedy policy from the start to the goal, -1 on a hole or a loop; the states met
 * are tagged base + action. */
static int greedy_path_length(int64_t base) {
    int64_t s = START;
    int steps = 0;
    for (;;) {
        if (path_tag[s] >= base) return -1;
        int a = greedy_first(s);
        path_tag[s] = base + a;
        int64_t i = s * A + a;
        steps++;
        if (outcome[i] == GOAL) return steps;
        if (outcome[i] == FAIL) return -1;
        s = next_state[i];
    }
}

static inline double linear(double a, double b, double c, int64_t k) {
    return (double)k >= c ? b : a + (b - a) * ((double)k / c);
}

static void *read_n(FILE *f, size_t size, size_t n) {
    void *p = malloc(size * (n ? n : 1));
    if (!p || fread(p, size, n, f) != n) { fprintf(stderr, "qlearning_loop: short input\n"); exit(2); }
    return p;
}

int main(int argc, char **argv) {
    if (argc != 3) { fprintf(stderr, "usage: qlearning_loop IN OUT\n"); return 2; }
    FILE *in = fopen(argv[1], "rb");
    if (!in) { perror(argv[1]); return 2; }
    int64_t *head = read_n(in, 8, 5);
    S = head[0]; A = head[1]; E = head[2]; MAX_STEPS = head[3]; START = head[4];
    double *hp = read_n(in, 8, 7);
    uint64_t *seed = read_n(in, 8, 4);
    for (int i = 0; i < 4; i++) st[i] = seed[i];
    next_state = read_n(in, 8, S * A);
    reward = read_n(in, 8, S * A);
    outcome = read_n(in, 1, S * A);
    valid = read_n(in, 1, S * A);
    fclose(in);
    const double gamma = hp[0];
    Q = calloc(S * A, sizeof(double));
    path_tag = calloc(S, sizeof(int64_t));
    int8_t *t_out = calloc(E, 1);
    int32_t *t_len = calloc(E, 4), *t_greedy = calloc(E, 4);
    float *t_ret = calloc(E, 4);

    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    int64_t base = 0;
    int dirty = 1;
    for (int64_t ep = 0; ep < E; ep++) {
        const double eps = linear(hp[1], hp[2], hp[3], ep);
        const double alpha = linear(hp[4], hp[5], hp[6], ep);
        int64_t s = START;
        double G = 0.0;
        int end = CONTINUE, T = 0;
        while (MAX_STEPS > T) {
            int a = epsilon_greedy(s, eps);
            int64_t i = s * A + a;
            int64_t s2 = next_state[i];
            double r = reward[i];
            int o = outcome[i];
            T++;
            G += r;
            double target = r;
            if (o == CONTINUE) target += gamma * max_valid(s2);
            double q_old = Q[i];
            Q[i] = q_old + alpha * (target - q_old);
            if (!dirty) { /* may the last greedy walk have changed? */
                int64_t g = path_tag[s] - base;
                if (g >= 0) {
                    double q = Q[i];
                    int keeps = a == g ? q >= q_old
                                       : (q < Q[s * A + g] || (q == Q[s * A + g] && a > g));
                    if (!keeps) dirty = greedy_first(s) != g;
                }
            }
            if (o != CONTINUE) { end = o; break; }
            s = s2;
        }
        t_out[ep] = (int8_t)end;
        t_len[ep] = T;
        t_ret[ep] = (float)G;
        if (dirty) {
            base += A;
            t_greedy[ep] = greedy_path_length(base);
        } else {
            t_greedy[ep] = t_greedy[ep - 1];
        }
        dirty = 0;
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double seconds = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);

    FILE *out = fopen(argv[2], "wb");
    if (!out) { perror(argv[2]); return 2; }
    fwrite(&seconds, 8, 1, out);
    fwrite(Q, 8, S * A, out);
    fwrite(t_out, 1, E, out);
    fwrite(t_len, 4, E, out);
    fwrite(t_ret, 4, E, out);
    fwrite(t_greedy, 4, E, out);
    fclose(out);
    return 0;
}
