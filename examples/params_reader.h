/*
 * params_reader.h: the parameter file of `mmgen export-params` (format version 1, see
 * runtime/scenario/params_file.py), read strictly with the C library alone: a file of another
 * shape, a missing, repeated or unknown section, a number that is not one, are refused in one line.
 *
 * Shared by the examples (closed_loop.c, sampled_loop.c): include it after the solver's header
 * and the short macro names (ROBOTS, STATE_SIZE, PARAM_SIZE, SOLVER_NAME ...), with PROGRAM
 * defined as the program's name for its messages.  Static functions only: one copy per program.
 */
#ifndef MMGEN_EXAMPLE_PARAMS_READER_H
#define MMGEN_EXAMPLE_PARAMS_READER_H

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef PROGRAM
#error "define PROGRAM (the program's name, a string) before including params_reader.h"
#endif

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
    fprintf(stderr, PROGRAM ": %s:%d: %s%s\n", reader->path, reader->line, message, detail);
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
        fprintf(stderr, PROGRAM ": %s:%d: expected %s, got '%s'\n", reader->path, reader->line,
                what, token);
        return 0;
    }
    if (!isfinite(*value)) {
        fprintf(stderr, PROGRAM ": %s:%d: %s must be finite, got %s\n", reader->path,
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
        fprintf(stderr, PROGRAM ": %s:%d: expected %s (a count), got '%s'\n", reader->path,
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
                PROGRAM ": %s:%d: '%s' has %ld values but the solver %s expects %ld (%s): "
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
        fprintf(stderr, PROGRAM ": cannot open %s\n", path);
        return 0;
    }
    for (;;) {
        if (!next_token(&reader, keyword)) {
            ok = fail(&reader, "unexpected end of file, expected a keyword or 'end'", "");
            break;
        }
        if (strcmp(keyword, "end") == 0) {
            if (next_token(&reader, keyword)) {
                fprintf(stderr, PROGRAM ": %s:%d: text after 'end': '%s'\n", path, reader.line,
                        keyword);
                ok = 0;
            }
            break;
        }
        for (k = 0; k < SECTIONS && strcmp(keyword, required[k]) != 0; ++k) {
        }
        if (k == SECTIONS) {
            fprintf(stderr, PROGRAM ": %s:%d: unknown keyword '%s'\n", path, reader.line, keyword);
            ok = 0;
            break;
        }
        if (seen[k]++) {
            fprintf(stderr, PROGRAM ": %s:%d: '%s' appears twice\n", path, reader.line, keyword);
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
                        PROGRAM ": %s:%d: the file is for the shape N=%ld n=%ld q=%ld z=%ld, "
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
            fprintf(stderr, PROGRAM ": %s: missing section '%s'\n", path, required[k]);
            ok = 0;
        }
    }
    if (ok && !(run->end_time > 0.0 && run->step > 0.0 && run->arrival_speed >= 0.0)) {
        fprintf(stderr, PROGRAM ": %s: need end_time > 0, step > 0 and arrival_speed >= 0, "
                        "got %g, %g, %g\n", path, run->end_time, run->step, run->arrival_speed);
        ok = 0;
    }
    if (ok && !(run->end_time / run->step <= MAX_STEPS)) {
        fprintf(stderr, PROGRAM ": %s: end_time / step = %g steps, more than this program "
                        "counts (%g)\n", path, run->end_time / run->step, MAX_STEPS);
        ok = 0;
    }
    return ok;
}

#endif /* MMGEN_EXAMPLE_PARAMS_READER_H */
