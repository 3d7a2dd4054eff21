/* errors.h: a Python exception of the model, as the C model reports it (README.md).
 *
 * The kinds are the model's exception classes: ValueError and its subclasses KinematicsError,
 * SingularityError (a KinematicsError) and BallLeftBoard (a KinematicsError that carries the state
 * reached), and ArithmeticError (linalg's QR iteration that does not converge). The message is
 * str() of the Python exception, byte for byte.
 */
#ifndef BALLPLATE_ERRORS_H
#define BALLPLATE_ERRORS_H

#include <stddef.h>

#include "compat.h"

typedef enum {
    ERR_NONE = 0,
    ERR_VALUE,           /* ValueError */
    ERR_KINEMATICS,      /* pantograph.KinematicsError */
    ERR_SINGULARITY,     /* pantograph.SingularityError */
    ERR_BALL_LEFT_BOARD, /* plant.BallLeftBoard */
    ERR_ARITHMETIC       /* ArithmeticError */
} ErrorKind;

#define MODEL_MESSAGE_SIZE 1024

typedef struct {
    ErrorKind kind;
    char message[MODEL_MESSAGE_SIZE];
} ModelError;

/* Whether an error of kind `kind` is caught by `except KinematicsError` (its subclasses too). */
int error_is_kinematics(ErrorKind kind);

/* Record the error (kind and message) in err (which may be NULL) and return kind. The message is
 * `format` with each {...} replaced by the next argument, as Python's f-string would print it:
 *   {r}      repr() of a double                 {d}   repr() of an int64_t (long long)
 *                                              {u}   repr() of a uint64_t (unsigned long long)
 *   {SPEC}   format(double, SPEC), e.g. {.3g}   {s}   a C string as it is
 *   {q}      repr() of a C string: 'text'       {t4}  repr() of a tuple of 4 doubles (const double *)
 *   {{ }}    literal braces
 * A message longer than MODEL_MESSAGE_SIZE - 1 bytes is cut (it never overflows). */
int model_fail(ModelError *err, ErrorKind kind, const char *format, ...);

/* The same into a caller's buffer (as snprintf: returns the whole length). */
int model_format(char *buf, size_t n, const char *format, ...);

/* Copy a compat.h error (py_err) into err as the Python exception it stands for (ValueError,
 * OverflowError and ZeroDivisionError are all ArithmeticError or ValueError subclasses; the model
 * reports them by their message): returns the kind, ERR_NONE when e has no error. */
int model_from_py(ModelError *err, const py_err *e);

#endif /* BALLPLATE_ERRORS_H */
