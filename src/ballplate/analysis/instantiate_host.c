/* The cold instantiation of one FMI 2.0 FMU in a host not written in Python, for `ballplate bench`.
 *
 * Usage: instantiate_host FMU_DIR MODEL
 * FMU_DIR is an extracted FMU. Loads binaries/linux64/MODEL.so, instantiates it, initialises it,
 * takes one step of 1 ms, frees it, and prints "seconds S" (from before dlopen to after the
 * initialisation, wall clock). Exit 0 when every call returned fmi2OK, 2 on a usage or load error,
 * 3 when the instantiation failed (the FMU's logger said why, on stdout).
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h" /* the FMI standard's, in fmu/native/vendor/fmi/ (bench.py compiles with -I it) */

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)category;
    printf("[%s %d] %s\n", name, status, message);
}

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "instantiate_host: no symbol %s\n", name);
        exit(2);
    }
    return f;
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: instantiate_host FMU_DIR MODEL\n");
        return 2;
    }
    char path[8192], guid[128] = "", resources[8300];
    snprintf(path, sizeof path, "%s/modelDescription.xml", argv[1]);
    FILE *f = fopen(path, "rb");
    static char xml[1 << 20];
    size_t n = f ? fread(xml, 1, sizeof xml - 1, f) : 0;
    if (f) fclose(f);
    xml[n] = '\0';
    const char *g = strstr(xml, "guid=\"");
    if (!g || sscanf(g + 6, "%127[^\"]", guid) != 1) {
        fprintf(stderr, "instantiate_host: no guid in %s\n", path);
        return 2;
    }
    double start = now();
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "instantiate_host: %s\n", dlerror());
        return 2;
    }
    fmi2InstantiateTYPE *instantiate = symbol(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = symbol(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = symbol(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init = symbol(lib, "fmi2ExitInitializationMode");
    fmi2DoStepTYPE *do_step = symbol(lib, "fmi2DoStep");
    fmi2TerminateTYPE *terminate = symbol(lib, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = symbol(lib, "fmi2FreeInstance");
    static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    snprintf(resources, sizeof resources, "file://%s/resources", argv[1]);
    fmi2Component c = instantiate("cold", fmi2CoSimulation, guid, resources, &callbacks, fmi2False, fmi2False);
    if (!c) return 3;
    int status = setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) | enter(c) | exit_init(c);
    double seconds = now() - start;
    status |= do_step(c, 0.0, 1e-3, fmi2True) | terminate(c);
    free_instance(c);
    printf("seconds %.6f\n", seconds);
    return status ? 1 : 0;
}
