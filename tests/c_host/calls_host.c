/*
 * wheelrail/host/native/fmi_calls.c's six calls against the fake FMI functions of fake_fmi.c,
 * in a process without Python (tests/test_hot_calls.py runs it under AddressSanitizer and
 * UndefinedBehaviorSanitizer): every argument of a block arrives as given, the getters' values
 * come back, the status is the function's, fmi3DoStep's out-arguments land in the block.
 * Prints "calls ok" and exits 0, else names the first check that failed and exits 1.
 */
#include <stdio.h>
#include <string.h>

#include "fake_fmi.h"
#include "fmi_calls.h"

static int failures = 0;

static void check(int ok, const char *what) {
    if (!ok && failures++ == 0) fprintf(stderr, "calls_host: %s\n", what);
}

static void array_calls(FakeRecord *r, int fmi3) {
    unsigned vr[3] = {7, 9, 11};
    double in[4] = {1.5, -2.5, 3.5, 4.5}, out[4] = {0};
    WrArrayCall set = {fmi3 ? (WrFmiFunction)fmi3SetFloat64 : (WrFmiFunction)fmi2SetReal, r, vr, 3, in, 4};
    WrArrayCall get = {fmi3 ? (WrFmiFunction)fmi3GetFloat64 : (WrFmiFunction)fmi2GetReal, r, vr, 3, out, 4};
    size_t n = fmi3 ? 4 : 3;
    r->status = 1;
    check((fmi3 ? wr_set3(&set) : wr_set2(&set)) == 1, "set: the function's status");
    check(r->n_vr == 3 && r->vr[0] == 7 && r->vr[2] == 11, "set: the value references");
    check(r->n_values == n && r->values[0] == 1.5 && r->values[n - 1] == in[n - 1], "set: the values");
    r->status = 0, r->offset = 100.0;
    check((fmi3 ? wr_get3(&get) : wr_get2(&get)) == 0, "get: the function's status");
    check(out[0] == 107.0 && out[1] == 109.25 && out[2] == 111.5, "get: the values");
    check(fmi3 ? out[3] == 100.75 : out[3] == 0.0, "get: nValues (FMI 3.0) or not written (FMI 2.0)");
}

static void step_calls(FakeRecord *r, int fmi3) {
    WrStepCall step = {fmi3 ? (WrFmiFunction)fmi3DoStep : (WrFmiFunction)fmi2DoStep, r, 0.25, 8e-5, 1,
                       true, true, true, 0.0};
    r->status = 2, r->terminate = 1;
    check((fmi3 ? wr_step3(&step) : wr_step2(&step)) == 2, "doStep: the function's status");
    check(r->t == 0.25 && r->h == 8e-5 && r->no_set_prior == 1, "doStep: t, h, noSetFMUStatePriorToCurrentPoint");
    if (fmi3)
        check(!step.event_handling_needed && step.terminate && !step.early_return &&
              step.last_successful_time == 0.25 + 8e-5, "fmi3DoStep: the out-arguments");
}

int main(void) {
    for (int fmi3 = 0; fmi3 <= 1; fmi3++) {
        FakeRecord r;
        memset(&r, 0, sizeof r);
        array_calls(&r, fmi3);
        step_calls(&r, fmi3);
        check(r.calls == 3, "one call of the FMU's function per call");
    }
    if (failures) return 1;
    printf("calls ok\n");
    return 0;
}
