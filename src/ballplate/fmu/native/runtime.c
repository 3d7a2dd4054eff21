/* Starting the Python runtime a self-contained FMU carries (binaries/PLATFORM/python/, see
 * fmu/runtime.py): isolated from the host's environment (no PYTHONHOME, PYTHONPATH, user
 * site-packages, site module, bytecode writing or signal handlers) and homed at the FMU's own files,
 * with the module search path its zip of standard-library modules and its lib-dynload folder, in
 * UTF-8 mode (whatever the host's locale: its zip holds no other codecs, and paths are UTF-8), and
 * marked with the option -X ballplate_runtime=HOME (sys._xoptions), which the FMUs' entry modules
 * look for.
 *
 * Compiled only into the self-contained kind, with the headers of the Python the runtime is, so that
 * PyConfig's layout is that libpython's. The functions are looked up in the loaded libpython (the
 * loader links no libpython).
 */
#include <Python.h>

#include <dlfcn.h>
#include <string.h>

#include "pyhost_common.h"

typedef void (*init_preconfig_t)(PyPreConfig *);
typedef PyStatus (*preinitialize_t)(const PyPreConfig *);
typedef void (*init_config_t)(PyConfig *);
typedef PyStatus (*set_string_t)(PyConfig *, wchar_t **, const char *);
typedef PyStatus (*append_t)(PyWideStringList *, const wchar_t *);
typedef PyStatus (*initialize_t)(const PyConfig *);
typedef int (*is_exception_t)(PyStatus);
typedef void (*clear_t)(PyConfig *);
typedef wchar_t *(*decode_t)(const char *, size_t *);
typedef void (*free_t)(void *);

/* The symbol `name` of lib into *slot; -1 (and why) if it is missing. */
static int need(void *lib, const char *name, void **slot, char *why, size_t size)
{
    *slot = dlsym(lib, name);
    if (!*slot) pyhost_put(why, size, "its libpython lacks %s", name);
    return *slot ? 0 : -1;
}

static int failed(PyStatus status, is_exception_t is_exception, const char *what, char *why, size_t size)
{
    if (!is_exception(status)) return 0;
    pyhost_put(why, size, "%s: %s%s%s", what, status.func ? status.func : "", status.func ? ": " : "",
               status.err_msg ? status.err_msg : "failed");
    return -1;
}

int pyhost_runtime_initialize(void *lib, const char *home, const char *zip, const char *dynload, char *why,
                              size_t size)
{
    init_preconfig_t init_preconfig;
    preinitialize_t preinitialize;
    init_config_t init_config;
    set_string_t set_string;
    append_t append;
    initialize_t initialize;
    is_exception_t is_exception;
    clear_t clear;
    decode_t decode;
    free_t raw_free;
    if (need(lib, "PyPreConfig_InitIsolatedConfig", (void **)&init_preconfig, why, size) ||
        need(lib, "Py_PreInitialize", (void **)&preinitialize, why, size) ||
        need(lib, "PyConfig_InitIsolatedConfig", (void **)&init_config, why, size) ||
        need(lib, "PyConfig_SetBytesString", (void **)&set_string, why, size) ||
        need(lib, "PyWideStringList_Append", (void **)&append, why, size) ||
        need(lib, "Py_InitializeFromConfig", (void **)&initialize, why, size) ||
        need(lib, "PyStatus_Exception", (void **)&is_exception, why, size) ||
        need(lib, "PyConfig_Clear", (void **)&clear, why, size) ||
        need(lib, "Py_DecodeLocale", (void **)&decode, why, size) ||
        need(lib, "PyMem_RawFree", (void **)&raw_free, why, size))
        return -1;
    PyPreConfig preconfig;
    init_preconfig(&preconfig);
    preconfig.utf8_mode = 1;
    if (failed(preinitialize(&preconfig), is_exception, "Py_PreInitialize", why, size)) return -1;
    PyConfig config;
    init_config(&config); /* isolated: no environment variables, no user site, no signal handlers */
    config.site_import = 0;
    config.write_bytecode = 0;
    config.install_signal_handlers = 0;
    config.user_site_directory = 0;
    config.pathconfig_warnings = 0;
    config.module_search_paths_set = 1;
    char executable[4200], option[4200];
    /* none there: sys.executable names no Python of the host's */
    pyhost_put(executable, sizeof executable, "%s/bin/python3", home);
    pyhost_put(option, sizeof option, "ballplate_runtime=%s", home);
    int rc = failed(set_string(&config, &config.home, home), is_exception, "home", why, size);
    if (rc == 0)
        rc = failed(set_string(&config, &config.executable, executable), is_exception, "executable", why, size);
    struct { PyWideStringList *list; const char *text; } items[] = {
        {&config.module_search_paths, zip}, {&config.module_search_paths, dynload}, {&config.xoptions, option}};
    for (size_t i = 0; rc == 0 && i < sizeof items / sizeof *items; i++) {
        wchar_t *wide = decode(items[i].text, NULL);
        if (!wide) {
            pyhost_put(why, size, "cannot decode %s", items[i].text);
            rc = -1;
            break;
        }
        rc = failed(append(items[i].list, wide), is_exception, "module search path", why, size);
        raw_free(wide);
    }
    if (rc == 0) rc = failed(initialize(&config), is_exception, "Py_InitializeFromConfig", why, size);
    clear(&config);
    return rc;
}
