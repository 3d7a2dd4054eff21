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

#include "pyhost_common.h"

typedef int (*is_exception_t)(PyStatus);

/* The functions used, by name from the loaded libpython, of the types of its headers. */
typedef struct {
    void (*init_preconfig)(PyPreConfig *);
    PyStatus (*preinitialize)(const PyPreConfig *);
    void (*init_config)(PyConfig *);
    PyStatus (*set_string)(PyConfig *, wchar_t **, const char *);
    PyStatus (*append)(PyWideStringList *, const wchar_t *);
    PyStatus (*initialize)(const PyConfig *);
    is_exception_t is_exception;
    void (*clear)(PyConfig *);
    wchar_t *(*decode)(const char *, size_t *);
    void (*raw_free)(void *);
} runtime_api_t;

/* api's functions from lib; 0, else -1 with why naming the missing ones. */
static int resolve(void *lib, runtime_api_t *api, char *why, size_t size)
{
    const pyhost_symbol table[] = {
        {"PyPreConfig_InitIsolatedConfig", (void **)&api->init_preconfig},
        {"Py_PreInitialize", (void **)&api->preinitialize},
        {"PyConfig_InitIsolatedConfig", (void **)&api->init_config},
        {"PyConfig_SetBytesString", (void **)&api->set_string},
        {"PyWideStringList_Append", (void **)&api->append},
        {"Py_InitializeFromConfig", (void **)&api->initialize},
        {"PyStatus_Exception", (void **)&api->is_exception},
        {"PyConfig_Clear", (void **)&api->clear},
        {"Py_DecodeLocale", (void **)&api->decode},
        {"PyMem_RawFree", (void **)&api->raw_free},
    };
    char missing[400];
    if (pyhost_lookup(lib, table, PYHOST_COUNT(table), ", ", missing, sizeof missing) == 0) return 0;
    pyhost_put(why, size, "its libpython lacks %s", missing);
    return -1;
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
    runtime_api_t api;
    if (resolve(lib, &api, why, size) != 0) return -1;
    PyPreConfig preconfig;
    api.init_preconfig(&preconfig);
    preconfig.utf8_mode = 1;
    if (failed(api.preinitialize(&preconfig), api.is_exception, "Py_PreInitialize", why, size)) return -1;
    PyConfig config;
    api.init_config(&config); /* isolated: no environment variables, no user site, no signal handlers */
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
    int rc = failed(api.set_string(&config, &config.home, home), api.is_exception, "home", why, size);
    if (rc == 0)
        rc = failed(api.set_string(&config, &config.executable, executable), api.is_exception, "executable", why,
                    size);
    struct { PyWideStringList *list; const char *text; } items[] = {
        {&config.module_search_paths, zip}, {&config.module_search_paths, dynload}, {&config.xoptions, option}};
    for (size_t i = 0; rc == 0 && i < sizeof items / sizeof *items; i++) {
        wchar_t *wide = api.decode(items[i].text, NULL);
        if (!wide) {
            pyhost_put(why, size, "cannot decode %s", items[i].text);
            rc = -1;
            break;
        }
        rc = failed(api.append(items[i].list, wide), api.is_exception, "module search path", why, size);
        api.raw_free(wide);
    }
    if (rc == 0) rc = failed(api.initialize(&config), api.is_exception, "Py_InitializeFromConfig", why, size);
    api.clear(&config);
    return rc;
}
