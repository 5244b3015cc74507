/*
 * closed_loop.c: the closed loop of a generated mmgen solver, in plain C99.
 *
 *   closed_loop PARAMS_FILE [FINAL_STATE_FILE]
 *
 * PARAMS_FILE is written by `mmgen export-params [SCENARIO] -o PARAMS_FILE`
 * (format: see runtime/scenario/params_file.py or the README, "Embedding the generated
 * C").  The program checks that the file's shape and counts match the
 * solver it was compiled with, integrates xdot = f(x, p) with the classical
 * fixed-step Runge-Kutta method (RK4) until every robot has arrived in its
 * target disk or the end time is reached, and prints each robot's
 * end-effector position and distance to target.  FINAL_STATE_FILE, when
 * given, receives the final time and state as `time T`, `state COUNT`, then
 * the values (%.17g).
 *
 * Exit status: 0 arrived or end time reached; 1 bad input or I/O error;
 * 3 a step left the domain of L (an avoidance function reached 0, or a
 * joint angle th_m, m >= 2, jumped through 0): use a smaller step.
 *
 * The solver: by default the paper's shape in ../generated/mm_N4_n3_q7_z7.
 * For another generated solver compile with -DSOLVER=<name> and
 * -DSOLVER_MACROS=<NAME> (its name in upper case), as the Makefile and
 * CMakeLists.txt beside this file do.
 */
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef SOLVER
#define SOLVER mm_N4_n3_q7_z7
#define SOLVER_MACROS MM_N4_N3_Q7_Z7
#endif
#ifndef SOLVER_MACROS
#error "define SOLVER_MACROS (the solver name in upper case) together with SOLVER"
#endif

/* Two expansion levels, so that SOLVER is replaced before # and ## apply. */
#define STRINGIFY(x) #x
#define HEADER_OF(name) STRINGIFY(name.h)
#define STRINGIFY_VALUE(x) STRINGIFY(x)
#define JOIN_(a, b) a##b
#define JOIN(a, b) JOIN_(a, b)

#include HEADER_OF(SOLVER)

/* Short names for the solver's functions and macros. */
#define solver_rhs JOIN(SOLVER, _rhs)
#define solver_lyapunov JOIN(SOLVER, _lyapunov)
#define ROBOTS JOIN(SOLVER_MACROS, _ROBOTS)
#define LINKS JOIN(SOLVER_MACROS, _LINKS)
#define ELLIPSES JOIN(SOLVER_MACROS, _ELLIPSES)
#define RODS JOIN(SOLVER_MACROS, _RODS)
#define ROBOT_STATE_SIZE JOIN(SOLVER_MACROS, _ROBOT_STATE_SIZE)
#define STATE_SIZE JOIN(SOLVER_MACROS, _STATE_SIZE)
#define PARAM_SIZE JOIN(SOLVER_MACROS, _PARAM_SIZE)
#define WORK_SIZE JOIN(SOLVER_MACROS, _WORK_SIZE)
#define P_TARGET JOIN(SOLVER_MACROS, _P_TARGET)
#define SOLVER_NAME STRINGIFY_VALUE(SOLVER)

/* Within a robot's block of the state: x, y, th_0..th_n, v, w_0..w_n. */
#define SPEED_OFFSET (LINKS + 3)

enum { EXIT_DONE = 0, EXIT_BAD_INPUT = 1, EXIT_LEFT_DOMAIN = 3 };

#define PROGRAM "closed_loop"
#include "params_reader.h"

/* ------------------------------------------------------------- the loop */

/* Integrator memory: four stages, one trial state, the solver's work. */
typedef struct {
    double k1[STATE_SIZE], k2[STATE_SIZE], k3[STATE_SIZE], k4[STATE_SIZE];
    double trial[STATE_SIZE];
    double work[WORK_SIZE];
} Stages;

/* The joint-limit barrier |th_m| > 0 (m >= 2) is positive on both sides of
 * th_m = 0, so a step can jump across it unseen: count the joint angles
 * whose sign differs between `from` and `to`. */
static int joint_crossings(const double *from, const double *to)
{
    int i, m, crossings = 0;
    for (i = 0; i < ROBOTS; ++i) {
        for (m = 2; m <= LINKS; ++m) {
            const int k = i * ROBOT_STATE_SIZE + 2 + m;
            crossings += (from[k] > 0.0) != (to[k] > 0.0);
        }
    }
    return crossings;
}

/* One classical Runge-Kutta step of length h, in place.  Returns the number
 * of avoidance functions <= 0 summed over the four stage evaluations, or
 * else the number of joint-angle sign changes (0: the step stayed inside
 * the domain of L, and x is updated). */
static int rk4_step(double *x, const double *p, double h, Stages *s)
{
    int outside, k;
    outside = solver_rhs(x, p, s->k1, s->work);
    for (k = 0; k < STATE_SIZE; ++k) {
        s->trial[k] = x[k] + 0.5 * h * s->k1[k];
    }
    outside += solver_rhs(s->trial, p, s->k2, s->work);
    for (k = 0; k < STATE_SIZE; ++k) {
        s->trial[k] = x[k] + 0.5 * h * s->k2[k];
    }
    outside += solver_rhs(s->trial, p, s->k3, s->work);
    for (k = 0; k < STATE_SIZE; ++k) {
        s->trial[k] = x[k] + h * s->k3[k];
    }
    outside += solver_rhs(s->trial, p, s->k4, s->work);
    if (outside) {
        return outside;
    }
    for (k = 0; k < STATE_SIZE; ++k) {
        s->trial[k] = x[k] + h / 6.0 * (s->k1[k] + 2.0 * s->k2[k] + 2.0 * s->k3[k] + s->k4[k]);
    }
    outside = joint_crossings(x, s->trial);
    if (outside) {
        return outside;
    }
    for (k = 0; k < STATE_SIZE; ++k) {
        x[k] = s->trial[k];
    }
    return 0;
}

static double distance_to_target(const double *x, const double *p, int i)
{
    const double dx = x[i * ROBOT_STATE_SIZE] - p[P_TARGET + 2 * i];
    const double dy = x[i * ROBOT_STATE_SIZE + 1] - p[P_TARGET + 2 * i + 1];
    return sqrt(dx * dx + dy * dy);
}

/* In its target disk with the platform speed and every angular speed below
 * the arrival speed. */
static int has_arrived(const double *x, const Run *run, int i)
{
    int k;
    if (!(distance_to_target(x, run->parameters, i) < run->target_radius[i])) {
        return 0;
    }
    for (k = SPEED_OFFSET; k < ROBOT_STATE_SIZE; ++k) {
        if (!(fabs(x[i * ROBOT_STATE_SIZE + k]) < run->arrival_speed)) {
            return 0;
        }
    }
    return 1;
}

static int arrived_count(const double *x, const Run *run)
{
    int i, arrived = 0;
    for (i = 0; i < ROBOTS; ++i) {
        arrived += has_arrived(x, run, i);
    }
    return arrived;
}

static int write_final_state(const char *path, double t, const double *x)
{
    int k;
    FILE *file = fopen(path, "w");
    if (!file) {
        fprintf(stderr, "closed_loop: cannot write %s\n", path);
        return 0;
    }
    fprintf(file, "# final state written by closed_loop\ntime %.17g\nstate %d\n", t, STATE_SIZE);
    for (k = 0; k < STATE_SIZE; ++k) {
        fprintf(file, "%.17g\n", x[k]);
    }
    fprintf(file, "end\n");
    return fclose(file) == 0;
}

int main(int argc, char **argv)
{
    /* static: the parameter vector grows as N^2 (n+1)^2; main runs once. */
    static Run run;
    static Stages stages;
    double *x = run.state;
    double t = 0.0, steps, lyapunov_start, lyapunov_end;
    long step_count, total_steps;
    int outside = 0, arrived, i;
    const char *status;

    if (argc < 2 || argc > 3) {
        fprintf(stderr, "usage: %s PARAMS_FILE [FINAL_STATE_FILE]\n"
                        "  PARAMS_FILE: written by 'mmgen export-params [SCENARIO] -o FILE'\n",
                argv[0]);
        return EXIT_BAD_INPUT;
    }
    if (!read_run(argv[1], &run)) {
        return EXIT_BAD_INPUT;
    }
    if (solver_lyapunov(x, run.parameters, &lyapunov_start, stages.work) != 0) {
        fprintf(stderr, "closed_loop: %s: the initial state is outside the domain of L "
                        "(an avoidance function is <= 0)\n", argv[1]);
        return EXIT_BAD_INPUT;
    }
    printf("solver %s (N=%d robots, n=%d links, q=%d ellipses, z=%d rods), file %s\n",
           SOLVER_NAME, ROBOTS, LINKS, ELLIPSES, RODS, argv[1]);
    printf("RK4, step %g, until all robots arrive or t = %g\n", run.step, run.end_time);

    /* Step k ends at t = k h (a product, so no rounding piles up); the last
     * step is shortened to end exactly at end_time. */
    steps = ceil(run.end_time / run.step * (1.0 - 1e-12));
    total_steps = (long)steps;
    arrived = arrived_count(x, &run);
    for (step_count = 0; step_count < total_steps && arrived < ROBOTS; ++step_count) {
        const double t_next = step_count + 1 == total_steps ? run.end_time
                                                            : (double)(step_count + 1) * run.step;
        outside = rk4_step(x, run.parameters, t_next - t, &stages);
        if (outside) {
            break;
        }
        t = t_next;
        arrived = arrived_count(x, &run);
    }
    solver_lyapunov(x, run.parameters, &lyapunov_end, stages.work);

    if (outside) {
        status = "left_domain";
    } else if (arrived == ROBOTS) {
        status = "arrived";
    } else {
        status = "end_time";
    }
    printf("status %s at t = %.6g after %ld steps; %d of %d robots arrived\n", status, t,
           step_count, arrived, ROBOTS);
    if (outside) {
        printf("  the step from t = %.6g left the domain of L (%d avoidance values <= 0 or "
               "joint angles through 0): use a smaller step\n", t, outside);
    }
    printf("L(0) = %.6g, L(t) = %.6g\n", lyapunov_start, lyapunov_end);
    printf("robot  end-effector x, y          target x, y               distance   radius   arrived\n");
    for (i = 0; i < ROBOTS; ++i) {
        printf("%5d  %11.6f %11.6f   %11.6f %11.6f   %10.3e  %7.4f   %s\n", i + 1,
               x[i * ROBOT_STATE_SIZE], x[i * ROBOT_STATE_SIZE + 1],
               run.parameters[P_TARGET + 2 * i], run.parameters[P_TARGET + 2 * i + 1],
               distance_to_target(x, run.parameters, i), run.target_radius[i],
               has_arrived(x, &run, i) ? "yes" : "no");
    }
    if (argc == 3 && !write_final_state(argv[2], t, x)) {
        return EXIT_BAD_INPUT;
    }
    return outside ? EXIT_LEFT_DOMAIN : EXIT_DONE;
}
