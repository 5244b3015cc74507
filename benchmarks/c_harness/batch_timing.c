/*
 * Timing harness for the batched right-hand side of an mmgen solver against
 * single calls, side by side in one process.
 *
 * The library is opened with dlopen and both entry points are called through
 * function pointers, as an external caller would.  In every round each target
 * runs over the K states for at least SECONDS (single: K calls of
 * <prefix>_rhs; batch: one call of <prefix>_rhs_batch with count K), in
 * alternating order, so a noisy machine slows both alike and their ratio per
 * round is measured side by side.
 *
 * usage: batch_timing INPUT LIB PREFIX WORK_SIZE verify
 *        batch_timing INPUT LIB PREFIX WORK_SIZE time SECONDS ROUNDS
 *        batch_timing clock SECONDS
 * INPUT: binary file of int32 nx, int32 np, int32 K, then p[np], then x[K][nx]
 *        (the format of rhs_timing.c).
 * verify: one line per state, "<index> <max |batch - single|> <bit-identical 0/1>".
 * time: one line per round, "<ns per state, single> <ns per state, batch>
 *       <ns per dependent double add>" (the last: see clock_add).
 * clock: ns per dependent double add, alone.
 */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <math.h>

typedef int (*rhs_fn)(const double *, const double *, double *, double *);
typedef int (*batch_fn)(size_t, const double *, const double *, double *, double *);

static void die(const char *message, const char *detail)
{
    fprintf(stderr, "batch_timing: %s%s%s\n", message, detail ? ": " : "", detail ? detail : "");
    exit(2);
}

static void *checked_calloc(size_t count, size_t size)
{
    void *block = calloc(count ? count : 1, size ? size : 1);
    if (!block) {
        die("out of memory", NULL);
    }
    return block;
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static volatile int sink;
static volatile double seed_value = 1e-300;

/* ns per double add in a chain of dependent adds, over >= seconds.  The
 * compiler may not reorder or merge them (no -ffast-math), so each waits
 * for the one before: with the add latency in cycles (3 on AMD Zen 3 and
 * Intel since Skylake... 4 there) this gives the cycles per ns the process
 * actually gets on a loaded machine, measured on the same clock as the
 * targets. */
static double clock_add(double seconds)
{
    long adds = 0;
    double start = now(), elapsed, step = seed_value, sum = 0.0;
    int i;
    do {
        for (i = 0; i < 1000000; ++i) {
            sum += step;
        }
        adds += 1000000;
        elapsed = now() - start;
    } while (elapsed < seconds);
    seed_value = sum;
    return 1e9 * elapsed / (double)adds;
}

/* ns per state of `which` (0: single calls, 1: one batch call), over >= seconds. */
static double time_target(int which, rhs_fn rhs, batch_fn batch, int nx, int count, const double *p,
    const double *x, double *xdot, double *work, double seconds)
{
    long states = 0;
    double start = now(), elapsed;
    int s, outside = 0;
    do {
        if (which) {
            outside += batch((size_t)count, x, p, xdot, work);
        } else {
            for (s = 0; s < count; ++s) {
                outside += rhs(x + (size_t)nx * s, p, xdot + (size_t)nx * s, work) != 0;
            }
        }
        states += count;
        elapsed = now() - start;
    } while (elapsed < seconds);
    sink += outside;
    return 1e9 * elapsed / (double)states;
}

int main(int argc, char **argv)
{
    int header[3], nx, np, count, s, j, round, rounds;
    double *p, *x, *single, *batched, *work, seconds;
    long work_size;
    char name[256];
    void *library;
    rhs_fn rhs;
    batch_fn batch;
    FILE *file;

    if (argc == 3 && strcmp(argv[1], "clock") == 0) {
        printf("%.4f\n", clock_add(atof(argv[2])));
        return 0;
    }
    if (argc < 6) {
        die("usage: batch_timing INPUT LIB PREFIX WORK_SIZE verify | time SECONDS ROUNDS | clock SECONDS",
            NULL);
    }
    file = fopen(argv[1], "rb");
    if (!file || fread(header, sizeof(int), 3, file) != 3) {
        die("cannot read the header of", argv[1]);
    }
    nx = header[0];
    np = header[1];
    count = header[2];
    p = checked_calloc((size_t)np, sizeof(double));
    x = checked_calloc((size_t)nx * count, sizeof(double));
    if (fread(p, sizeof(double), (size_t)np, file) != (size_t)np
        || fread(x, sizeof(double), (size_t)nx * count, file) != (size_t)nx * count) {
        die("truncated input", argv[1]);
    }
    fclose(file);
    library = dlopen(argv[2], RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        die("cannot open", dlerror());
    }
    snprintf(name, sizeof name, "%s_rhs", argv[3]);
    *(void **)&rhs = dlsym(library, name);
    snprintf(name, sizeof name, "%s_rhs_batch", argv[3]);
    *(void **)&batch = dlsym(library, name);
    if (!rhs || !batch) {
        die("no such symbol", name);
    }
    work_size = atol(argv[4]);
    work = checked_calloc((size_t)work_size, sizeof(double));
    single = checked_calloc((size_t)nx * count, sizeof(double));
    batched = checked_calloc((size_t)nx * count, sizeof(double));

    if (strcmp(argv[5], "verify") == 0) {
        for (s = 0; s < count; ++s) {
            rhs(x + (size_t)nx * s, p, single + (size_t)nx * s, work);
        }
        batch((size_t)count, x, p, batched, work);
        for (s = 0; s < count; ++s) {
            double worst = 0.0;
            const double *a = single + (size_t)nx * s, *b = batched + (size_t)nx * s;
            for (j = 0; j < nx; ++j) {
                double d = fabs(a[j] - b[j]);
                worst = d > worst ? d : worst;
            }
            printf("%d %.17g %d\n", s, worst, memcmp(a, b, sizeof(double) * (size_t)nx) == 0);
        }
        return 0;
    }
    if (strcmp(argv[5], "time") != 0 || argc < 8) {
        die("mode must be verify or time SECONDS ROUNDS", argv[5]);
    }
    seconds = atof(argv[6]);
    rounds = atoi(argv[7]);
    for (round = 0; round < rounds; ++round) {
        double ns[2], add;
        int first = round % 2;
        ns[first] = time_target(first, rhs, batch, nx, count, p, x, single, work, seconds);
        ns[!first] = time_target(!first, rhs, batch, nx, count, p, x, batched, work, seconds);
        add = clock_add(0.2 * seconds);
        printf("%.1f %.1f %.4f\n", ns[0], ns[1], add);
        fflush(stdout);
    }
    return 0;
}
