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

/* More steps than this are refused (the step counter is a long, >= 32 bits). */
#define MAX_STEPS 2e9

/* Tokens (keywords, names, numbers) are at most TOKEN_LENGTH characters. */
#define TOKEN_LENGTH 127
#define TOKEN_FORMAT "%127s"

/* Everything one run needs, read from the parameter file. */
typedef struct {
    char solver[TOKEN_LENGTH + 1];
    double parameters[PARAM_SIZE];
    double state[STATE_SIZE];
    double target_radius[ROBOTS];
    double end_time, step, arrival_speed;
} Run;

/* ------------------------------------------------------------- reading */

typedef struct {
    FILE *file;
    const char *path;
    int line;
} Reader;

/* The next whitespace-separated token, skipping '#' comments; 0 at the end. */
static int next_token(Reader *reader, char token[TOKEN_LENGTH + 1])
{
    int c;
    for (;;) {
        c = getc(reader->file);
        if (c == EOF) {
            return 0;
        }
        if (c == '\n') {
            reader->line++;
        } else if (c == '#') {
            while ((c = getc(reader->file)) != EOF && c != '\n') {
            }
            if (c == EOF) {
                return 0;
            }
            reader->line++;
        } else if (!isspace(c)) {
            break;
        }
    }
    ungetc(c, reader->file);
    return fscanf(reader->file, TOKEN_FORMAT, token) == 1;
}

static int fail(const Reader *reader, const char *message, const char *detail)
{
    fprintf(stderr, "closed_loop: %s:%d: %s%s\n", reader->path, reader->line, message, detail);
    return 0;
}

static int read_number(Reader *reader, const char *what, double *value)
{
    char token[TOKEN_LENGTH + 1], *end;
    if (!next_token(reader, token)) {
        return fail(reader, "unexpected end of file, expected ", what);
    }
    *value = strtod(token, &end);
    if (end == token || *end != '\0') {
        fprintf(stderr, "closed_loop: %s:%d: expected %s, got '%s'\n", reader->path, reader->line,
                what, token);
        return 0;
    }
    if (!isfinite(*value)) {
        fprintf(stderr, "closed_loop: %s:%d: %s must be finite, got %s\n", reader->path,
                reader->line, what, token);
        return 0;
    }
    return 1;
}

static int read_count(Reader *reader, const char *what, long *count)
{
    char token[TOKEN_LENGTH + 1], *end;
    if (!next_token(reader, token)) {
        return fail(reader, "unexpected end of file, expected ", what);
    }
    *count = strtol(token, &end, 10);
    if (end == token || *end != '\0' || *count < 0) {
        fprintf(stderr, "closed_loop: %s:%d: expected %s (a count), got '%s'\n", reader->path,
                reader->line, what, token);
        return 0;
    }
    return 1;
}

/* `keyword COUNT` then COUNT numbers; COUNT must be what the solver expects. */
static int read_section(Reader *reader, const char *keyword, double *values, long expected,
                        const char *macro)
{
    long count, k;
    if (!read_count(reader, keyword, &count)) {
        return 0;
    }
    if (count != expected) {
        fprintf(stderr,
                "closed_loop: %s:%d: '%s' has %ld values but the solver %s expects %ld (%s): "
                "the file was exported for another shape\n",
                reader->path, reader->line, keyword, count, SOLVER_NAME, expected, macro);
        return 0;
    }
    for (k = 0; k < count; ++k) {
        if (!read_number(reader, keyword, values + k)) {
            return 0;
        }
    }
    return 1;
}

static int read_run(const char *path, Run *run)
{
    /* Sections in the order of `required`; seen[k] counts how often each came. */
    static const char *const required[] = {"mmgen-params", "solver", "shape", "parameters",
                                           "state", "target_radius", "end_time", "step",
                                           "arrival_speed"};
    enum { SECTIONS = sizeof required / sizeof required[0] };
    int seen[SECTIONS] = {0};
    char keyword[TOKEN_LENGTH + 1];
    Reader reader;
    int ok = 1, k;
    reader.path = path;
    reader.line = 1;
    reader.file = fopen(path, "r");
    if (!reader.file) {
        fprintf(stderr, "closed_loop: cannot open %s\n", path);
        return 0;
    }
    for (;;) {
        if (!next_token(&reader, keyword)) {
            ok = fail(&reader, "unexpected end of file, expected a keyword or 'end'", "");
            break;
        }
        if (strcmp(keyword, "end") == 0) {
            if (next_token(&reader, keyword)) {
                fprintf(stderr, "closed_loop: %s:%d: text after 'end': '%s'\n", path, reader.line,
                        keyword);
                ok = 0;
            }
            break;
        }
        for (k = 0; k < SECTIONS && strcmp(keyword, required[k]) != 0; ++k) {
        }
        if (k == SECTIONS) {
            fprintf(stderr, "closed_loop: %s:%d: unknown keyword '%s'\n", path, reader.line, keyword);
            ok = 0;
            break;
        }
        if (seen[k]++) {
            fprintf(stderr, "closed_loop: %s:%d: '%s' appears twice\n", path, reader.line, keyword);
            ok = 0;
            break;
        }
        if (k == 0) {
            long version;
            ok = read_count(&reader, "the format version", &version);
            if (ok && version != 1) {
                ok = fail(&reader, "unsupported format version (this program reads version 1)", "");
            }
        } else if (k == 1) {
            ok = next_token(&reader, run->solver)
                 || fail(&reader, "unexpected end of file, expected the solver name", "");
        } else if (k == 2) {
            long shape[4];
            const long expected[4] = {ROBOTS, LINKS, ELLIPSES, RODS};
            int s;
            for (s = 0; s < 4 && ok; ++s) {
                ok = read_count(&reader, "a shape value (N n q z)", shape + s);
            }
            if (ok && memcmp(shape, expected, sizeof shape) != 0) {
                fprintf(stderr,
                        "closed_loop: %s:%d: the file is for the shape N=%ld n=%ld q=%ld z=%ld, "
                        "but this program was built with the solver %s (N=%ld n=%ld q=%ld z=%ld): "
                        "build it against the solver of that shape (make SOLVER_DIR=...)\n",
                        path, reader.line, shape[0], shape[1], shape[2], shape[3],
                        SOLVER_NAME, expected[0], expected[1], expected[2], expected[3]);
                ok = 0;
            }
        } else if (k == 3) {
            ok = read_section(&reader, "parameters", run->parameters, PARAM_SIZE, "PARAM_SIZE");
        } else if (k == 4) {
            ok = read_section(&reader, "state", run->state, STATE_SIZE, "STATE_SIZE");
        } else if (k == 5) {
            ok = read_section(&reader, "target_radius", run->target_radius, ROBOTS, "ROBOTS");
        } else if (k == 6) {
            ok = read_number(&reader, "the end time", &run->end_time);
        } else if (k == 7) {
            ok = read_number(&reader, "the step", &run->step);
        } else {
            ok = read_number(&reader, "the arrival speed", &run->arrival_speed);
        }
        if (!ok) {
            break;
        }
    }
    fclose(reader.file);
    for (k = 0; ok && k < SECTIONS; ++k) {
        if (!seen[k]) {
            fprintf(stderr, "closed_loop: %s: missing section '%s'\n", path, required[k]);
            ok = 0;
        }
    }
    if (ok && !(run->end_time > 0.0 && run->step > 0.0 && run->arrival_speed >= 0.0)) {
        fprintf(stderr, "closed_loop: %s: need end_time > 0, step > 0 and arrival_speed >= 0, "
                        "got %g, %g, %g\n", path, run->end_time, run->step, run->arrival_speed);
        ok = 0;
    }
    if (ok && !(run->end_time / run->step <= MAX_STEPS)) {
        fprintf(stderr, "closed_loop: %s: end_time / step = %g steps, more than this program "
                        "counts (%g)\n", path, run->end_time / run->step, MAX_STEPS);
        ok = 0;
    }
    return ok;
}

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
