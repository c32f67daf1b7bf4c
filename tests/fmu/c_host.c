/* A minimal FMI 2.0 co-simulation host with no Python in the process, as adcs-mc is: it
 * shows whether an FMU's binary loads and runs outside a Python host (pythonfmu's does
 * not unless libpython is loaded globally first) and times its doStep. check_fmpy.py
 * --pythonfmu builds and runs it.
 *
 *   c_host UNZIPPED_FMU_DIR MODEL_IDENTIFIER STEPS
 *
 * For FMUs with the rate_feedback example's variables: value references 0-5 the inputs
 * gyro_x..z, mag_x..z and 6-8 the outputs m_cmd_x..z (the pythonfmu example has the same).
 * HOST_PRELOAD_GLOBAL=LIB makes it dlopen LIB with RTLD_GLOBAL first. Prints the mean
 * time per doStep and a checksum of all outputs (equal checksums: equal outputs, to
 * round-off of the sum, which is the same for the same values). Exit 1 on any failure,
 * with the reason. */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    fprintf(stderr, "[%s status %d %s] %s\n", name, (int)status, category, message);
}

/* The guid attribute of modelDescription.xml (enough for the files this host is for). */
static const char *guid_of(const char *dir) {
    static char buf[1 << 16];
    char path[4096];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        perror(path);
        exit(1);
    }
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    char *g = strstr(buf, " guid=\"");
    char *end = g ? strchr(g + 7, '"') : NULL;
    if (end == NULL) {
        fprintf(stderr, "%s: no guid attribute\n", path);
        exit(1);
    }
    *end = '\0';
    return g + 7;
}

static void *symbol(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (p == NULL) {
        fprintf(stderr, "missing %s\n", name);
        exit(1);
    }
    return p;
}

static double seconds(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: c_host UNZIPPED_FMU_DIR MODEL_IDENTIFIER STEPS\n");
        return 2;
    }
    const char *pre = getenv("HOST_PRELOAD_GLOBAL");
    if (pre != NULL && dlopen(pre, RTLD_NOW | RTLD_GLOBAL) == NULL) {
        fprintf(stderr, "preload failed: %s\n", dlerror());
        return 1;
    }
    char so[4096], resources[4200];
    snprintf(so, sizeof so, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    void *lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "dlopen failed: %s\n", dlerror());
        return 1;
    }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)symbol(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)symbol(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter =
        (fmi2EnterInitializationModeTYPE *)symbol(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *leave =
        (fmi2ExitInitializationModeTYPE *)symbol(lib, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)symbol(lib, "fmi2SetReal");
    fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)symbol(lib, "fmi2GetReal");
    fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)symbol(lib, "fmi2DoStep");
    fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)symbol(lib, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)symbol(lib, "fmi2FreeInstance");

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    snprintf(resources, sizeof resources, "file://%s/resources", argv[1]);
    fmi2Component c = instantiate("c_host", fmi2CoSimulation, guid_of(argv[1]), resources, &cb,
                                  fmi2False, fmi2False);
    if (c == NULL) {
        fprintf(stderr, "fmi2Instantiate returned NULL\n");
        return 1;
    }
    if (setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning || enter(c) > fmi2Warning ||
        leave(c) > fmi2Warning) {
        fprintf(stderr, "initialisation failed\n");
        return 1;
    }
    const fmi2ValueReference in[6] = {0, 1, 2, 3, 4, 5}, out[3] = {6, 7, 8};
    long steps = atol(argv[3]);
    double in_step = 0.0, sum = 0.0;
    for (long k = 0; k < steps; k++) {
        /* Rates and a field that change every step, so no step repeats the last one. */
        double x[6] = {0.1, -0.05, 0.02, 2e-5, -1e-5, 3e-5 + (double)k * 1e-12};
        double m[3];
        if (set_real(c, in, 6, x) > fmi2Warning) {
            fprintf(stderr, "fmi2SetReal failed\n");
            return 1;
        }
        double t0 = seconds();
        fmi2Status s = do_step(c, (double)k * 0.1, 0.1, fmi2True);
        in_step += seconds() - t0;
        if (s > fmi2Warning || get_real(c, out, 3, m) > fmi2Warning) {
            fprintf(stderr, "fmi2DoStep or fmi2GetReal failed at step %ld\n", k);
            return 1;
        }
        sum += m[0] + m[1] + m[2];
    }
    printf("%s: %ld doSteps, %.3f us per doStep, checksum %.17g\n", argv[2], steps,
           in_step / (double)steps * 1e6, sum);
    terminate(c);
    free_instance(c);
    return 0;
}
