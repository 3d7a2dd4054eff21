/* harness_report.h: how each harness of tests/cmodel hands one call's outcome to its Python test:
 * kind[i] the ErrorKind the call returned (0: none), and at msg + i * stride its message, cut to
 * stride - 1 bytes (empty for none). */
#ifndef HARNESS_REPORT_H
#define HARNESS_REPORT_H

#include <stddef.h>
#include <string.h>

#include "errors.h"

static void report(int result, const ModelError *e, size_t i, int *kind, char *msg, size_t stride) {
    kind[i] = result;
    msg[i * stride] = '\0';
    if (result) {
        strncpy(msg + i * stride, e->message, stride - 1);
        msg[i * stride + stride - 1] = '\0';
    }
}

#endif /* HARNESS_REPORT_H */
