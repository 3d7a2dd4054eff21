/* The leaf of the loader: see pyhost_common.h. */
#include "pyhost_common.h"

#include <dlfcn.h>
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

size_t pyhost_lookup(void *lib, const pyhost_symbol *table, size_t n, const char *separator, char *missing,
                     size_t size)
{
    size_t lacking = 0;
    if (size) missing[0] = '\0';
    for (size_t i = 0; i < n; i++) {
        *table[i].slot = dlsym(lib, table[i].name);
        if (!*table[i].slot) pyhost_append(missing, size, "%s%s", lacking++ ? separator : "", table[i].name);
    }
    return lacking;
}
