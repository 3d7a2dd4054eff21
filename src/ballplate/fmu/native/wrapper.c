/* What fmi2.c and fmi3.c share: see wrapper.h. */
#include "wrapper.h"

#include <pthread.h>

const char *const wrapper_category[3] = {"logAll", "logStatusWarning", "logStatusError"};

int wrapper_ready(const char *runtime, const pyhost_symbol *table, size_t n, pyhost_report report, void *context)
{
    static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
    static int resolved = 0;
    static char missing[2048], message[4096]; /* not on the caller's (maybe small) stack: under lock */
    void *lib = pyhost_wrapper(report, context);
    if (!lib) return 0;
    pthread_mutex_lock(&lock);
    if (!resolved) {
        resolved = pyhost_lookup(lib, table, n, " ", missing, sizeof missing) == 0;
        if (!resolved) {
            pyhost_put(message, sizeof message, "ballplate: %s's wrapper lacks the FMI functions %s", runtime,
                       missing);
            report(context, PYHOST_ERROR, message);
        }
    }
    int ready = resolved;
    pthread_mutex_unlock(&lock);
    return ready;
}
