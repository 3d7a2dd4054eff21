/* The leaf of the loader: what its other files use, using nothing of theirs (nor Python): the
 * messages for the host's logger (pyhost_put, pyhost_append, pyhost_fail) and the one way symbols
 * are looked up in a library (pyhost_lookup).
 */
#ifndef BALLPLATE_PYHOST_COMMON_H
#define BALLPLATE_PYHOST_COMMON_H

#include <stddef.h>

/* How a message reaches the host's logger: level 0 info, 1 warning, 2 error. */
enum { PYHOST_INFO, PYHOST_WARNING, PYHOST_ERROR };
typedef void (*pyhost_report)(void *context, int level, const char *message);

#define PYHOST_MESSAGE_SIZE 8192 /* bytes of pyhost_fail's message, its NUL included */

/* snprintf into buffer, truncating long paths silently (messages, not data). */
__attribute__((format(printf, 3, 4))) void pyhost_put(char *buffer, size_t size, const char *format, ...);

/* pyhost_put at the end of what buffer holds. */
__attribute__((format(printf, 3, 4))) void pyhost_append(char *buffer, size_t size, const char *format, ...);

/* Report the error `format` says through the host's logger; -1 (for `return pyhost_fail(...)`). Its
 * buffer is static, not on the caller's (maybe small) stack: its callers are serialised (pyhost.c's
 * load_lock, under which everything that fails there runs). */
__attribute__((format(printf, 3, 4))) int pyhost_fail(pyhost_report report, void *context, const char *format, ...);

/* A symbol to look up: its name, and where its address goes (a function pointer's address, cast). */
typedef struct {
    const char *name;
    void **slot;
} pyhost_symbol;

#define PYHOST_COUNT(array) (sizeof(array) / sizeof *(array)) /* the n of a table */

/* dlsym each of the n symbols of table in lib into its slot (NULL for one lib lacks); the number
 * lib lacks, their names into missing (size bytes), separator between two. */
size_t pyhost_lookup(void *lib, const pyhost_symbol *table, size_t n, const char *separator, char *missing,
                     size_t size);

#endif
