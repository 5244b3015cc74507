/*
 * Timing harness for closed-loop right-hand sides xdot = f(x, p) in shared
 * libraries: the mmgen solver's <prefix>_rhs and CasADi's own generated code.
 *
 * Libraries are opened with dlopen, so one harness binary serves every solver
 * and both calling conventions, and every call goes through a function
 * pointer exactly as an external caller's would (nothing can be inlined into
 * or hoisted out of the loop).  Several targets are timed in one process,
 * in alternating bursts, so that a noisy machine slows them alike and their
 * ratio per round is measured side by side.
 *
 * usage: rhs_timing INPUT verify TARGET
 *        rhs_timing INPUT time SECONDS ROUNDS TARGET [TARGET ...]
 * TARGET: mmgen:LIB:SYMBOL:WORK_SIZE  (int SYMBOL(x, p, xdot, work))
 *         casadi:LIB:SYMBOL           (CasADi's SYMBOL and SYMBOL_work)
 * INPUT: binary file of int32 nx, int32 np, int32 K, then p[np], then x[K][nx].
 * verify: print xdot at every state, one line per state ("%.17g").
 * time: ROUNDS rounds; in each, every target cycles through the K states for
 * at least SECONDS; one line per round with "<ns per call>" per target.
 * RHS_TIMING_CLOCK=cpu in the environment: SECONDS and the ns are this
 * process's CPU time (CLOCK_PROCESS_CPUTIME_ID) instead of the monotonic
 * clock, for a machine shared by more jobs than cores.
 */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define MAX_TARGETS 8

typedef long long int casadi_int;   /* CasADi's default casadi_int */
typedef int (*mmgen_rhs_fn)(const double *, const double *, double *, double *);
typedef int (*casadi_fn)(const double **, double **, casadi_int *, double *, int);
typedef int (*casadi_work_fn)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);

struct target {
    int casadi;               /* 0: mmgen convention, 1: CasADi's */
    mmgen_rhs_fn mmgen_rhs;
    casadi_fn casadi_rhs;
    double *work;
    const double **arg;
    double **res;
    casadi_int *iw;
};

static void die(const char *message, const char *detail)
{
    fprintf(stderr, "rhs_timing: %s%s%s\n", message, detail ? ": " : "", detail ? detail : "");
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

static void *symbol_of(void *library, const char *name)
{
    void *symbol = dlsym(library, name);
    if (!symbol) {
        die("no such symbol", name);
    }
    return symbol;
}

/* Parses kind:LIB:SYMBOL[:WORK_SIZE] (the text is modified in place). */
static void open_target(struct target *t, char *spec)
{
    char *kind = strtok(spec, ":"), *path = strtok(NULL, ":"), *name = strtok(NULL, ":");
    char *work_text = strtok(NULL, ":");
    void *library, *symbol;

    memset(t, 0, sizeof *t);
    if (!kind || !path || !name) {
        die("target must be mmgen:LIB:SYMBOL:WORK_SIZE or casadi:LIB:SYMBOL, got", spec);
    }
    t->casadi = strcmp(kind, "casadi") == 0;
    if (!t->casadi && strcmp(kind, "mmgen") != 0) {
        die("target kind must be mmgen or casadi, got", kind);
    }
    library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        die("cannot open library", dlerror());
    }
    symbol = symbol_of(library, name);
    /* POSIX: a dlsym result converts to a function pointer; memcpy keeps ISO C quiet. */
    if (!t->casadi) {
        if (!work_text) {
            die("an mmgen target needs its WORK_SIZE", name);
        }
        memcpy(&t->mmgen_rhs, &symbol, sizeof t->mmgen_rhs);
        t->work = checked_calloc((size_t)atol(work_text), sizeof *t->work);
    } else {
        char work_name[256];
        casadi_work_fn work;
        casadi_int sz_arg, sz_res, sz_iw, sz_w;
        memcpy(&t->casadi_rhs, &symbol, sizeof t->casadi_rhs);
        snprintf(work_name, sizeof work_name, "%s_work", name);
        symbol = symbol_of(library, work_name);
        memcpy(&work, &symbol, sizeof work);
        if (work(&sz_arg, &sz_res, &sz_iw, &sz_w) != 0) {
            die("work-size query failed", work_name);
        }
        t->arg = checked_calloc((size_t)sz_arg, sizeof *t->arg);
        t->res = checked_calloc((size_t)sz_res, sizeof *t->res);
        t->iw = checked_calloc((size_t)sz_iw, sizeof *t->iw);
        t->work = checked_calloc((size_t)sz_w, sizeof *t->work);
    }
}

static void call(struct target *t, const double *x, const double *p, double *xdot)
{
    if (!t->casadi) {
        t->mmgen_rhs(x, p, xdot, t->work);
    } else {
        t->arg[0] = x;
        t->arg[1] = p;
        t->res[0] = xdot;
        t->casadi_rhs(t->arg, t->res, t->iw, t->work, 0);
    }
}

static clockid_t timing_clock = CLOCK_MONOTONIC;

static double now(void)
{
    struct timespec t;
    clock_gettime(timing_clock, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Calls cycling through the states for at least `seconds`; returns ns per call. */
static double burst(struct target *t, const double *x, int nx, int count, const double *p,
                    double *xdot, double seconds, double *checksum)
{
    long calls = 0;
    double started = now(), elapsed;
    do {
        int s;
        for (s = 0; s < count; ++s) {
            call(t, x + (size_t)s * (size_t)nx, p, xdot);
            *checksum += xdot[s % nx];
        }
        calls += count;
        elapsed = now() - started;
    } while (elapsed < seconds);
    return 1e9 * elapsed / (double)calls;
}

int main(int argc, char **argv)
{
    struct target targets[MAX_TARGETS];
    int nx, np, count, k, s, r, rounds = 0, ntargets, first;
    double seconds = 0.0, *p, *x, *xdot, checksum = 0.0;
    FILE *file;

    if (argc < 4) {
        die("usage: rhs_timing INPUT verify TARGET | "
            "rhs_timing INPUT time SECONDS ROUNDS TARGET [TARGET ...]", NULL);
    }
    file = fopen(argv[1], "rb");
    if (!file || fread(&nx, sizeof nx, 1, file) != 1 || fread(&np, sizeof np, 1, file) != 1
        || fread(&count, sizeof count, 1, file) != 1 || nx <= 0 || np <= 0 || count <= 0) {
        die("cannot read the header of", argv[1]);
    }
    p = checked_calloc((size_t)np, sizeof *p);
    x = checked_calloc((size_t)nx * (size_t)count, sizeof *x);
    xdot = checked_calloc((size_t)nx, sizeof *xdot);
    if (fread(p, sizeof *p, (size_t)np, file) != (size_t)np
        || fread(x, sizeof *x, (size_t)nx * (size_t)count, file) != (size_t)nx * (size_t)count) {
        die("truncated input", argv[1]);
    }
    fclose(file);

    if (strcmp(argv[2], "verify") == 0) {
        open_target(&targets[0], argv[3]);
        for (s = 0; s < count; ++s) {
            call(&targets[0], x + (size_t)s * (size_t)nx, p, xdot);
            for (k = 0; k < nx; ++k) {
                printf("%.17g%c", xdot[k], k + 1 < nx ? ' ' : '\n');
            }
        }
        return 0;
    }
    if (strcmp(argv[2], "time") != 0 || argc < 6) {
        die("mode must be verify TARGET or time SECONDS ROUNDS TARGET...", argv[2]);
    }
    if (getenv("RHS_TIMING_CLOCK") != NULL && strcmp(getenv("RHS_TIMING_CLOCK"), "cpu") == 0) {
        timing_clock = CLOCK_PROCESS_CPUTIME_ID;
    }
    seconds = atof(argv[3]);
    rounds = atoi(argv[4]);
    first = 5;
    ntargets = argc - first;
    if (ntargets > MAX_TARGETS || seconds <= 0.0 || rounds <= 0) {
        die("need 1..8 targets, SECONDS > 0 and ROUNDS > 0", NULL);
    }
    for (k = 0; k < ntargets; ++k) {
        open_target(&targets[k], argv[first + k]);
    }
    /* Warm up caches and branch predictors. */
    for (k = 0; k < ntargets; ++k) {
        burst(&targets[k], x, nx, count, p, xdot, seconds, &checksum);
    }
    for (r = 0; r < rounds; ++r) {
        for (k = 0; k < ntargets; ++k) {
            printf("%.3f%c", burst(&targets[k], x, nx, count, p, xdot, seconds, &checksum),
                   k + 1 < ntargets ? ' ' : '\n');
        }
    }
    /* The checksum keeps every result observable. */
    fprintf(stderr, "checksum %.17g\n", checksum);
    return 0;
}
