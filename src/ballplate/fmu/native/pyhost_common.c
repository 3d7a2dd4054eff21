/* The leaf of the loader: see pyhost_common.h. */
#include "pyhost_common.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

void pyhost_put(char *buffer, size_t size, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vsnprintf(buffer, size, format, args);
    va_end(args);
}

void pyhost_append(char *buffer, size_t size, const char *format, ...)
{
    size_t used = strlen(buffer);
    if (used + 1 >= size) return;
    va_list args;
    va_start(args, format);
    vsnprintf(buffer + used, size - used, format, args);
    va_end(args);
}

int pyhost_fail(pyhost_report report, void *context, const char *format, ...)
{
    static char message[PYHOST_MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    report(context, PYHOST_ERROR, message);
    return -1;
}
