/*
 * sampled_loop.c: the controller as a robot runs it, in plain C99: sampled at a fixed rate,
 * saturated, optionally with seeded measurement noise and a delay, the plant integrated over
 * each held interval by the generated <solver>_held_interval.
 *
 *   sampled_loop PARAMS_FILE control_period=T [accel_limit=A] [delay=D] [noise_position=S]
 *                [noise_angle=S] [noise_speed=S] [noise_seed=K] [arrival_dwell=D]
 *                [rtol=R] [atol=A] [final=FINAL_STATE_FILE]
 *
 * PARAMS_FILE is written by `mmgen export-params [SCENARIO] -o PARAMS_FILE` (its step is not
 * used: the held-interval integrator is adaptive).  The settings are the scenario's
 * [implementation] fields and [run] rtol, atol (docs/implementation.md); with the same ones this
 * program takes the same steps as `mmgen simulate` (mmgen.runtime.run.sampled), so its final
 * state agrees with the simulation's to round-off (measured on the paper scenario with a limit,
 * a delay and noise: the same bits; tests/codegen/test_sampled_embedding.py allows 1e-9):
 *
 *   at t_k = k T: measure (the true state plus noise), evaluate the controls on the measurement
 *   (outside the domain of L: brake, u = -measured speeds / T), clip each to accel_limit, and
 *   queue the input to act from t_k + delay (zero before the first acts);
 *   between those instants: integrate the plant with the acting input held;
 *   after each interval: the arrival test on the true state (inside the target disk, speeds
 *   below arrival_speed, for arrival_dwell); the run ends when all robots have arrived, at
 *   end_time, or where an avoidance value reaches 0 (contact, a speed or joint limit).
 *
 * Exit status: 0 arrived or end time reached; 1 bad input or I/O error; 3 the run ended at the
 * boundary of the domain of L (contact, speed limit, joint limit) or the step size collapsed.
 */
#include <stdint.h>

#ifndef SOLVER
#define SOLVER mm_N4_n3_q7_z7
#define SOLVER_MACROS MM_N4_N3_Q7_Z7
#endif
#ifndef SOLVER_MACROS
#error "define SOLVER_MACROS (the solver name in upper case) together with SOLVER"
#endif

#define STRINGIFY(x) #x
#define HELD_HEADER_OF(name) STRINGIFY(name##_held.h)
#define HELD_HEADER(name) HELD_HEADER_OF(name)
#define STRINGIFY_VALUE(x) STRINGIFY(x)
#define JOIN_(a, b) a##b
#define JOIN(a, b) JOIN_(a, b)

#include HELD_HEADER(SOLVER)

#define solver_controls JOIN(SOLVER, _controls)
#define solver_lyapunov JOIN(SOLVER, _lyapunov)
#define held_interval JOIN(SOLVER, _held_interval)
#define ROBOTS JOIN(SOLVER_MACROS, _ROBOTS)
#define LINKS JOIN(SOLVER_MACROS, _LINKS)
#define ELLIPSES JOIN(SOLVER_MACROS, _ELLIPSES)
#define RODS JOIN(SOLVER_MACROS, _RODS)
#define ROBOT_STATE_SIZE JOIN(SOLVER_MACROS, _ROBOT_STATE_SIZE)
#define STATE_SIZE JOIN(SOLVER_MACROS, _STATE_SIZE)
#define CONTROL_SIZE JOIN(SOLVER_MACROS, _CONTROL_SIZE)
#define PARAM_SIZE JOIN(SOLVER_MACROS, _PARAM_SIZE)
#define WORK_SIZE JOIN(SOLVER_MACROS, _WORK_SIZE)
#define HELD_WORK_SIZE JOIN(SOLVER_MACROS, _HELD_WORK_SIZE)
#define HELD_EVENT JOIN(SOLVER_MACROS, _HELD_EVENT)
#define HELD_STEP_COLLAPSE JOIN(SOLVER_MACROS, _HELD_STEP_COLLAPSE)
#define HELD_BAD_ARGUMENTS JOIN(SOLVER_MACROS, _HELD_BAD_ARGUMENTS)
#define P_TARGET JOIN(SOLVER_MACROS, _P_TARGET)
#define SOLVER_NAME STRINGIFY_VALUE(SOLVER)

#define PROGRAM "sampled_loop"
#include "params_reader.h"

/* Within a robot's block of the state: x, y, th_0..th_n, v, w_0..w_n. */
#define SPEED_OFFSET (LINKS + 3)
#define CONTROLS_PER_ROBOT (LINKS + 2)
/* Inputs computed but not yet acting: the delay may span this many periods, less one. */
#define QUEUE 64

enum { EXIT_DONE = 0, EXIT_BAD_INPUT = 1, EXIT_LEFT_DOMAIN = 3 };

typedef struct {
    double control_period, accel_limit, delay, noise[3], arrival_dwell, rtol, atol;
    uint64_t noise_seed;
    const char *final;
} Settings;

/* ------------------------------------------------------------- the noise */

/* SplitMix64 and Box-Muller, as mmgen.runtime.run.noise: normal(k, j) depends on (seed, k, j) only. */
static uint64_t mix(uint64_t z)
{
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

static double uniform(uint64_t key, uint64_t counter)
{
    const uint64_t word = mix(key + (counter + 1) * UINT64_C(0x9E3779B97F4A7C15));
    return ((double)(word >> 11) + 0.5) * 0x1p-53;
}

static double normal(uint64_t seed, uint64_t sample, uint64_t j)
{
    const uint64_t key = mix(seed + UINT64_C(0x9E3779B97F4A7C15));
    const uint64_t c = sample * (uint64_t)STATE_SIZE + j;
    const double u1 = uniform(key, 2 * c), u2 = uniform(key, 2 * c + 1);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * 3.141592653589793 * u2);
}

/* ------------------------------------------------------------- settings */

static int read_settings(int argc, char **argv, Settings *s)
{
    static const char *const names[] = {"control_period", "accel_limit", "delay", "noise_position",
                                        "noise_angle", "noise_speed", "arrival_dwell", "rtol", "atol",
                                        "noise_seed", "final"};
    double *const slots[] = {&s->control_period, &s->accel_limit, &s->delay, &s->noise[0], &s->noise[1],
                             &s->noise[2], &s->arrival_dwell, &s->rtol, &s->atol};
    int a, k;
    s->control_period = 0.0;
    s->accel_limit = HUGE_VAL;
    s->delay = s->noise[0] = s->noise[1] = s->noise[2] = s->arrival_dwell = 0.0;
    s->rtol = 1e-6;
    s->atol = 1e-9;
    s->noise_seed = 0;
    s->final = NULL;
    for (a = 2; a < argc; ++a) {
        const char *eq = strchr(argv[a], '=');
        char *end;
        size_t length = eq ? (size_t)(eq - argv[a]) : 0;
        for (k = 0; k < 11 && !(eq && strlen(names[k]) == length && strncmp(argv[a], names[k], length) == 0);
             ++k) {
        }
        if (k == 11) {
            fprintf(stderr, PROGRAM ": unknown setting '%s' (expected NAME=VALUE, NAME one of control_period, "
                            "accel_limit, delay, noise_position, noise_angle, noise_speed, noise_seed, "
                            "arrival_dwell, rtol, atol, final)\n", argv[a]);
            return 0;
        }
        if (k == 10) {
            s->final = eq + 1;
            continue;
        }
        if (k == 9) {
            unsigned long long seed = strtoull(eq + 1, &end, 10);
            if (end == eq + 1 || *end != '\0' || eq[1] == '-') {
                fprintf(stderr, PROGRAM ": noise_seed: expected an integer >= 0, got '%s'\n", eq + 1);
                return 0;
            }
            s->noise_seed = (uint64_t)seed;
            continue;
        }
        *slots[k] = strtod(eq + 1, &end);
        if (end == eq + 1 || *end != '\0' || *slots[k] < 0.0 || *slots[k] != *slots[k]) {
            fprintf(stderr, PROGRAM ": %s: expected a number >= 0, got '%s'\n", names[k], eq + 1);
            return 0;
        }
    }
    if (!(s->control_period > 0.0) || !(s->accel_limit > 0.0) || !(s->rtol + s->atol > 0.0)) {
        fprintf(stderr, PROGRAM ": need control_period > 0, accel_limit > 0 and rtol + atol > 0\n");
        return 0;
    }
    if (!(s->delay < (QUEUE - 1) * s->control_period)) {
        fprintf(stderr, PROGRAM ": delay %g spans more than %d control periods (QUEUE)\n", s->delay, QUEUE - 1);
        return 0;
    }
    return 1;
}

/* ------------------------------------------------------------- the loop */

typedef struct {
    double work[HELD_WORK_SIZE];
    double measured[STATE_SIZE];
    double queue_u[QUEUE][CONTROL_SIZE];
    double queue_t[QUEUE];
} Memory;

/* The input of sample k from the true state x: measured, evaluated (or braking), clipped. */
static int command(const double *x, long k, const double *p, const Settings *s, Memory *m, double *u)
{
    int j, i, braking;
    const int noisy = s->noise[0] > 0.0 || s->noise[1] > 0.0 || s->noise[2] > 0.0;
    for (j = 0; j < STATE_SIZE; ++j) {
        const int r = j % ROBOT_STATE_SIZE;
        const double sigma = r < 2 ? s->noise[0] : (r < SPEED_OFFSET ? s->noise[1] : s->noise[2]);
        m->measured[j] = noisy ? x[j] + sigma * normal(s->noise_seed, (uint64_t)k, (uint64_t)j) : x[j];
    }
    braking = solver_controls(m->measured, p, u, m->work) != 0;
    for (j = 0; j < CONTROL_SIZE; ++j) {
        braking |= !isfinite(u[j]);
    }
    for (i = 0; i < ROBOTS && braking; ++i) {        /* stop every measured speed within one period */
        for (j = 0; j < CONTROLS_PER_ROBOT; ++j) {
            u[i * CONTROLS_PER_ROBOT + j] = -m->measured[i * ROBOT_STATE_SIZE + SPEED_OFFSET + j]
                                            / s->control_period;
        }
    }
    for (j = 0; j < CONTROL_SIZE; ++j) {
        u[j] = u[j] > s->accel_limit ? s->accel_limit : (u[j] < -s->accel_limit ? -s->accel_limit : u[j]);
    }
    return braking;
}

static double distance_to_target(const double *x, const double *p, int i)
{
    const double dx = x[i * ROBOT_STATE_SIZE] - p[P_TARGET + 2 * i];
    const double dy = x[i * ROBOT_STATE_SIZE + 1] - p[P_TARGET + 2 * i + 1];
    return sqrt(dx * dx + dy * dy);
}

/* Home and at rest (the rule of mmgen.runtime.run.sampled.ArrivalWatch). */
static int at_rest_home(const double *x, const Run *run, int i)
{
    const double dx = x[i * ROBOT_STATE_SIZE] - run->parameters[P_TARGET + 2 * i];
    const double dy = x[i * ROBOT_STATE_SIZE + 1] - run->parameters[P_TARGET + 2 * i + 1];
    double fastest = 0.0;
    int k;
    for (k = SPEED_OFFSET; k < ROBOT_STATE_SIZE; ++k) {
        const double speed = fabs(x[i * ROBOT_STATE_SIZE + k]);
        fastest = speed > fastest ? speed : fastest;
    }
    return dx * dx + dy * dy < run->target_radius[i] * run->target_radius[i] && fastest < run->arrival_speed;
}

int main(int argc, char **argv)
{
    static Run run;
    static Memory m;
    static const char *const outcome[] = {"arrived", "end_time", "left the domain of L", "step collapse"};
    double *x = run.state, u_now[CONTROL_SIZE] = {0.0}, since[ROBOTS], t = 0.0, h = 0.0, lyapunov;
    long counters[4] = {0, 0, 0, 0}, count = 0, event = -1, samples = 0, braking = 0;
    int head = 0, size = 0, code = 0, arrived[ROBOTS], all = 0, status = 1, i, j;
    Settings s;

    if (argc < 3) {
        fprintf(stderr, "usage: %s PARAMS_FILE control_period=T [NAME=VALUE ...]\n", argv[0]);
        return EXIT_BAD_INPUT;
    }
    if (!read_run(argv[1], &run) || !read_settings(argc, argv, &s)) {
        return EXIT_BAD_INPUT;
    }
    if (solver_lyapunov(x, run.parameters, &lyapunov, m.work) != 0) {
        fprintf(stderr, PROGRAM ": %s: the initial state is outside the domain of L\n", argv[1]);
        return EXIT_BAD_INPUT;
    }
    for (i = 0; i < ROBOTS; ++i) {
        since[i] = NAN;
        arrived[i] = 0;
    }
    for (;;) {
        double t_next;
        if ((double)samples * s.control_period <= t) {            /* a sample instant */
            const int slot = (head + size) % QUEUE;
            braking += command(x, samples, run.parameters, &s, &m, m.queue_u[slot]);
            m.queue_t[slot] = (double)samples * s.control_period + s.delay;
            ++size;
            ++samples;
        }
        while (size && m.queue_t[head] <= t) {                     /* an input starts to act */
            memcpy(u_now, m.queue_u[head], sizeof u_now);
            head = (head + 1) % QUEUE;
            --size;
        }
        t_next = (double)samples * s.control_period;
        t_next = size && m.queue_t[head] < t_next ? m.queue_t[head] : t_next;
        t_next = run.end_time < t_next ? run.end_time : t_next;
        code = held_interval(&t, t_next, x, u_now, run.parameters, s.rtol, s.atol, &h, 0, &count, NULL, NULL,
                             NULL, counters, &event, m.work);
        if (code == HELD_BAD_ARGUMENTS) {
            fprintf(stderr, PROGRAM ": the held-interval integrator refused [%.17g, %.17g]\n", t, t_next);
            return EXIT_BAD_INPUT;
        }
        for (i = 0, all = 1; i < ROBOTS; ++i) {
            const int holds = at_rest_home(x, &run, i);
            if (!holds) {
                since[i] = NAN;
            } else if (isnan(since[i])) {
                since[i] = t;
            }
            arrived[i] = holds && t - since[i] >= s.arrival_dwell;
            all &= arrived[i];
        }
        if (code == HELD_EVENT) {
            status = 2;
            break;
        }
        if (code == HELD_STEP_COLLAPSE) {
            status = 3;
            break;
        }
        if (all) {
            status = 0;
            break;
        }
        if (t >= run.end_time) {
            break;
        }
    }
    printf("solver %s (N=%d, n=%d, q=%d, z=%d), file %s\n", SOLVER_NAME, ROBOTS, LINKS, ELLIPSES, RODS, argv[1]);
    printf("sampled every %g, accel_limit %g, delay %g, noise %g %g %g (seed %llu), rtol %g, atol %g\n",
           s.control_period, s.accel_limit, s.delay, s.noise[0], s.noise[1], s.noise[2],
           (unsigned long long)s.noise_seed, s.rtol, s.atol);
    printf("status %s at t = %.9f after %ld samples (%ld braking), %ld steps\n", outcome[status], t, samples,
           braking, counters[0]);
    if (status == 2) {
        printf("  avoidance value %ld reached 0 (its name: the solver header's avoidance layout)\n", event);
    }
    printf("robot  distance to target  arrived since\n");
    for (i = 0; i < ROBOTS; ++i) {
        printf("%5d  %18.6e  %s%.6f\n", i + 1, distance_to_target(x, run.parameters, i), arrived[i] ? "" : "not ",
               arrived[i] ? since[i] : t);
    }
    if (s.final) {
        FILE *file = fopen(s.final, "w");
        if (!file) {
            fprintf(stderr, PROGRAM ": cannot write %s\n", s.final);
            return EXIT_BAD_INPUT;
        }
        fprintf(file, "# final state written by sampled_loop\ntime %.17g\nstate %d\n", t, STATE_SIZE);
        for (j = 0; j < STATE_SIZE; ++j) {
            fprintf(file, "%.17g\n", x[j]);
        }
        fprintf(file, "end\n");
        if (fclose(file) != 0) {
            fprintf(stderr, PROGRAM ": cannot write %s\n", s.final);
            return EXIT_BAD_INPUT;
        }
    }
    return status >= 2 ? EXIT_LEFT_DOMAIN : EXIT_DONE;
}
