/* errors.c: the model's exceptions and their messages (errors.h). */
#include "errors.h"

#include <stdarg.h>
#include <stdint.h>
#include <string.h>

int error_is_kinematics(ErrorKind kind) {
    return kind == ERR_KINEMATICS || kind == ERR_SINGULARITY || kind == ERR_BALL_LEFT_BOARD;
}

/* Append text to buf[*len ...] (cut at n - 1), keeping *len the whole length. */
static void append(char *buf, size_t n, size_t *len, const char *text, size_t count) {
    if (*len + 1 < n) {
        size_t room = n - 1 - *len;
        memcpy(buf + *len, text, count < room ? count : room);
    }
    *len += count;
}

/* repr() of a Python str of plain ASCII without quotes or backslashes in it: 'text'. */
static int repr_string(const char *s, char *out, size_t n) {
    size_t len = 0;
    append(out, n, &len, "'", 1);
    append(out, n, &len, s, strlen(s));
    append(out, n, &len, "'", 1);
    if (n) out[len < n ? len : n - 1] = '\0';
    return (int)len;
}

/* repr() of an unsigned 64-bit int (a UInt64 of FMI 3.0 may be beyond int64). */
static int repr_uint64(uint64_t v, char *out, size_t n) {
    char digits[24];
    int k = 0;
    do {
        digits[k++] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v);
    size_t len = 0;
    while (k > 0) append(out, n, &len, &digits[--k], 1);
    if (n) out[len < n ? len : n - 1] = '\0';
    return (int)len;
}

/* One {directive}: its text for the next argument, into piece (of `size` bytes); its length. */
static int directive(const char *spec, size_t spec_len, va_list *args, char *piece, size_t size) {
    char s[32];
    if (spec_len >= sizeof s) return -1;
    memcpy(s, spec, spec_len);
    s[spec_len] = '\0';
    if (strcmp(s, "r") == 0) return py_repr(va_arg(*args, double), piece, size);
    if (strcmp(s, "d") == 0) return py_repr_int64((int64_t)va_arg(*args, long long), piece, size);
    if (strcmp(s, "u") == 0) return repr_uint64((uint64_t)va_arg(*args, unsigned long long), piece, size);
    if (strcmp(s, "s") == 0) {
        const char *text = va_arg(*args, const char *);
        size_t len = strlen(text);
        if (size) {
            size_t k = len < size - 1 ? len : size - 1;
            memcpy(piece, text, k);
            piece[k] = '\0';
        }
        return (int)len;
    }
    if (strcmp(s, "q") == 0) return repr_string(va_arg(*args, const char *), piece, size);
    if (strcmp(s, "t4") == 0) return py_repr_tuple(va_arg(*args, const double *), 4, piece, size);
    return py_format(va_arg(*args, double), s, piece, size);
}

static int vformat(char *buf, size_t n, const char *format, va_list args) {
    size_t len = 0;
    char piece[MODEL_MESSAGE_SIZE];
    va_list ap;
    va_copy(ap, args);
    for (const char *p = format; *p;) {
        if ((p[0] == '{' && p[1] == '{') || (p[0] == '}' && p[1] == '}')) {
            append(buf, n, &len, p, 1);
            p += 2;
        } else if (*p == '{') {
            const char *end = strchr(p, '}');
            int k = end ? directive(p + 1, (size_t)(end - p - 1), &ap, piece, sizeof piece) : -1;
            if (k < 0) {
                append(buf, n, &len, "?", 1);
                p = end ? end + 1 : p + strlen(p);
                continue;
            }
            append(buf, n, &len, piece, (size_t)k < sizeof piece ? (size_t)k : sizeof piece - 1);
            p = end + 1;
        } else {
            const char *next = strpbrk(p, "{}");
            size_t k = next ? (size_t)(next - p) : strlen(p);
            if (k == 0) k = 1; /* a lone '}' */
            append(buf, n, &len, p, k);
            p += k;
        }
    }
    va_end(ap);
    if (n) buf[len < n ? len : n - 1] = '\0';
    return (int)len;
}

int model_format(char *buf, size_t n, const char *format, ...) {
    va_list args;
    va_start(args, format);
    int len = vformat(buf, n, format, args);
    va_end(args);
    return len;
}

int model_fail(ModelError *err, ErrorKind kind, const char *format, ...) {
    if (err) {
        va_list args;
        va_start(args, format);
        err->kind = kind;
        vformat(err->message, sizeof err->message, format, args);
        va_end(args);
    }
    return (int)kind;
}

int model_from_py(ModelError *err, const py_err *e) {
    if (e == NULL || e->type == PY_OK) return ERR_NONE;
    ErrorKind kind = e->type == PY_VALUE_ERROR ? ERR_VALUE : ERR_ARITHMETIC;
    return model_fail(err, kind, "{s}", e->message ? e->message : "");
}
