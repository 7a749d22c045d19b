/* FMI 2.0 model exchange and co-simulation for a biogait model: the glue between an FMI
 * importer and one CasADi-generated function rate(x, u, p) -> (xdot, y), written once.
 * Co-simulation integrates the same rate with the embedded fixed-step RK4 of
 * FMU_CS_SUBSTEP seconds (fmi2DoStep): the contact's stiffness (eigenvalues near -1e4 1/s)
 * bounds an explicit step, and 0.1 ms matches biogait's own integration of the plant.
 *
 * Compiled by `biogait export-fmu` together with the generated rate function and
 * fmu_config.h, which defines the sizes, the function's name and the value references:
 *   FMU_NX states x, then their derivatives, FMU_NU inputs u, FMU_NY outputs y, FMU_NP
 *   parameters p, in that order from value reference 0 (modelDescription.xml says the
 *   same); FMU_RATE, FMU_RATE_WORK the generated function and its work-size query;
 *   FMU_JACOBIAN, FMU_JACOBIAN_WORK the generated dense Jacobian of (xdot, y) with respect
 *   to (x, u), (FMU_NX + FMU_NY) x (FMU_NX + FMU_NU) column-major, for
 *   fmi2GetDirectionalDerivative.
 * The types are those of the FMI 2.0 standard's fmi2TypesPlatform.h and
 * fmi2FunctionTypes.h (reals are doubles, booleans ints). No event indicators: the
 * contact is smooth.
 */
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_config.h"

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef struct {
  void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
  void *(*allocateMemory)(size_t, size_t);
  void (*freeMemory)(void *);
  void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
  fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;
typedef struct {
  fmi2Boolean newDiscreteStatesNeeded;
  fmi2Boolean terminateSimulation;
  fmi2Boolean nominalsOfContinuousStatesChanged;
  fmi2Boolean valuesOfContinuousStatesChanged;
  fmi2Boolean nextEventTimeDefined;
  fmi2Real nextEventTime;
} fmi2EventInfo;

#define EXPORT __attribute__((visibility("default")))

typedef long long int casadi_int;
int FMU_RATE(const double **arg, double **res, casadi_int *iw, double *w, int mem);
int FMU_RATE_WORK(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w);
int FMU_JACOBIAN(const double **arg, double **res, casadi_int *iw, double *w, int mem);
int FMU_JACOBIAN_WORK(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw,
                      casadi_int *sz_w);
enum { JAC_ROWS = FMU_NX + FMU_NY, JAC_COLUMNS = FMU_NX + FMU_NU };

static const double DEFAULT_PARAMETERS[FMU_NP] = FMU_DEFAULT_PARAMETERS;
static const double DEFAULT_STATES[FMU_NX] = FMU_DEFAULT_STATES;

enum { VR_X = 0, VR_XDOT = FMU_NX, VR_U = 2 * FMU_NX, VR_Y = 2 * FMU_NX + FMU_NU,
       VR_P = 2 * FMU_NX + FMU_NU + FMU_NY, VR_END = 2 * FMU_NX + FMU_NU + FMU_NY + FMU_NP };

typedef struct {
  double time, x[FMU_NX], u[FMU_NU], p[FMU_NP], xdot[FMU_NX], y[FMU_NY];
  double jacobian[JAC_ROWS * JAC_COLUMNS]; /* d(xdot, y)/d(x, u), column-major */
  int current; /* xdot and y belong to (time, x, u, p) */
  int initialized; /* after fmi2ExitInitializationMode: the fixed parameters are fixed */
  fmi2Type type;
  double last_successful_time;
  const double **arg;
  double **res, *w;
  casadi_int *iw;
  fmi2CallbackFunctions callbacks;
  char *name;
} Instance;

static void say(Instance *m, fmi2Status status, const char *text) {
  if (m->callbacks.logger)
    m->callbacks.logger(m->callbacks.componentEnvironment, m->name, status,
                        status == fmi2OK ? "logAll" : "logStatusError", "%s", text);
}

static fmi2Status evaluate(Instance *m) {
  if (m->current) return fmi2OK;
  m->arg[0] = m->x; m->arg[1] = m->u; m->arg[2] = m->p;
  m->res[0] = m->xdot; m->res[1] = m->y;
  if (FMU_RATE(m->arg, m->res, m->iw, m->w, 0)) {
    say(m, fmi2Error, "the model's rate function failed");
    return fmi2Error;
  }
  for (int i = 0; i < FMU_NX; ++i) {
    if (!isfinite(m->xdot[i])) {
      say(m, fmi2Discard, "the derivatives are not finite");
      return fmi2Discard;
    }
  }
  for (int i = 0; i < FMU_NY; ++i) {
    if (!isfinite(m->y[i])) {
      say(m, fmi2Discard, "the outputs are not finite");
      return fmi2Discard;
    }
  }
  m->current = 1;
  return fmi2OK;
}

static double *variable(Instance *m, fmi2ValueReference vr) {
  if (vr < VR_XDOT) return &m->x[vr];
  if (vr < VR_U) return &m->xdot[vr - VR_XDOT];
  if (vr < VR_Y) return &m->u[vr - VR_U];
  if (vr < VR_P) return &m->y[vr - VR_Y];
  if (vr < VR_END) return &m->p[vr - VR_P];
  return NULL;
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                      const fmi2String categories[]) {
  (void)c; (void)on; (void)n; (void)categories;
  return fmi2OK;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                     fmi2String location, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean logging) {
  (void)location; (void)visible; (void)logging;
  if ((type != fmi2ModelExchange && type != fmi2CoSimulation) || !guid ||
      strcmp(guid, FMU_GUID) != 0) return NULL;
  Instance *m = calloc(1, sizeof(Instance));
  if (!m) return NULL;
  m->type = type;
  casadi_int sz_arg, sz_res, sz_iw, sz_w, jac_arg, jac_res, jac_iw, jac_w;
  FMU_RATE_WORK(&sz_arg, &sz_res, &sz_iw, &sz_w);
  FMU_JACOBIAN_WORK(&jac_arg, &jac_res, &jac_iw, &jac_w);
  if (jac_arg > sz_arg) sz_arg = jac_arg;
  if (jac_res > sz_res) sz_res = jac_res;
  if (jac_iw > sz_iw) sz_iw = jac_iw;
  if (jac_w > sz_w) sz_w = jac_w;
  m->arg = calloc(sz_arg + 1, sizeof(double *));
  m->res = calloc(sz_res + 1, sizeof(double *));
  m->iw = calloc(sz_iw + 1, sizeof(casadi_int));
  m->w = calloc(sz_w + 1, sizeof(double));
  m->name = strdup(name ? name : "");
  if (functions) m->callbacks = *functions;
  memcpy(m->p, DEFAULT_PARAMETERS, sizeof m->p);
  memcpy(m->x, DEFAULT_STATES, sizeof m->x);
  return m;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
  Instance *m = c;
  if (!m) return;
  free(m->arg); free(m->res); free(m->iw); free(m->w); free(m->name); free(m);
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined,
                                      fmi2Real tolerance, fmi2Real start, fmi2Boolean stop_defined,
                                      fmi2Real stop) {
  (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop;
  ((Instance *)c)->time = start;
  ((Instance *)c)->last_successful_time = start;
  return fmi2OK;
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  ((Instance *)c)->initialized = 1;
  return fmi2OK;
}
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) {
  Instance *m = c;
  memcpy(m->p, DEFAULT_PARAMETERS, sizeof m->p);
  memcpy(m->x, DEFAULT_STATES, sizeof m->x);
  memset(m->u, 0, sizeof m->u);
  m->time = 0;
  m->current = 0;
  m->initialized = 0;
  return fmi2OK;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                              fmi2Real value[]) {
  Instance *m = c;
  for (size_t i = 0; i < n; ++i) {
    if (vr[i] >= VR_XDOT && vr[i] < VR_P && !(vr[i] >= VR_U && vr[i] < VR_Y)) {
      fmi2Status status = evaluate(m);
      if (status != fmi2OK) return status;
    }
    double *v = variable(m, vr[i]);
    if (!v) return fmi2Error;
    value[i] = *v;
  }
  return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                              const fmi2Real value[]) {
  Instance *m = c;
  for (size_t i = 0; i < n; ++i) {
    double *v = variable(m, vr[i]);
    if (!v || (vr[i] >= VR_XDOT && vr[i] < VR_U) || (vr[i] >= VR_Y && vr[i] < VR_P)) {
      say(m, fmi2Error, "that variable cannot be set");
      return fmi2Error;
    }
    if (vr[i] >= VR_P && m->initialized) {
      say(m, fmi2Error, "a fixed parameter cannot be set after initialization");
      return fmi2Error;
    }
    *v = value[i];
  }
  m->current = 0;
  return fmi2OK;
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 fmi2Integer value[]) {
  (void)c; (void)vr; (void)value;
  return n ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 fmi2Boolean value[]) {
  (void)c; (void)vr; (void)value;
  return n ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                fmi2String value[]) {
  (void)c; (void)vr; (void)value;
  return n ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Integer value[]) {
  (void)c; (void)vr; (void)value;
  return n ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                 const fmi2Boolean value[]) {
  (void)c; (void)vr; (void)value;
  return n ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                const fmi2String value[]) {
  (void)c; (void)vr; (void)value;
  return n ? fmi2Error : fmi2OK;
}

/* FMU states: not offered (the model description says so). */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
  (void)c; (void)s; (void)n;
  return fmi2Error;
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
  (void)c; (void)s; (void)b; (void)n;
  return fmi2Error;
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                          fmi2FMUstate *s) {
  (void)c; (void)b; (void)n; (void)s;
  return fmi2Error;
}
/* dz = d(unknowns z)/d(knowns v) dv: the unknowns derivatives or outputs, the knowns
 * states or inputs, by value reference; one evaluation of the generated Jacobian */
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference z[],
                                               size_t nz, const fmi2ValueReference v[], size_t nv,
                                               const fmi2Real dv[], fmi2Real dz[]) {
  Instance *m = c;
  double *J = m->jacobian;
  m->arg[0] = m->x; m->arg[1] = m->u; m->arg[2] = m->p;
  m->res[0] = J;
  if (FMU_JACOBIAN(m->arg, m->res, m->iw, m->w, 0)) return fmi2Error;
  m->current = 0; /* the work arrays were the Jacobian's */
  for (size_t i = 0; i < nz; ++i) {
    int row = z[i] >= VR_XDOT && z[i] < VR_U ? (int)(z[i] - VR_XDOT)
              : z[i] >= VR_Y && z[i] < VR_P ? FMU_NX + (int)(z[i] - VR_Y) : -1;
    if (row < 0) {
      say(m, fmi2Error, "a directional derivative's unknown is a derivative or an output");
      return fmi2Error;
    }
    dz[i] = 0.0;
    for (size_t j = 0; j < nv; ++j) {
      int column = v[j] < VR_XDOT ? (int)v[j]
                   : v[j] >= VR_U && v[j] < VR_Y ? FMU_NX + (int)(v[j] - VR_U) : -1;
      if (column < 0) {
        say(m, fmi2Error, "a directional derivative's known is a state or an input");
        return fmi2Error;
      }
      dz[i] += J[row + (size_t)column * JAC_ROWS] * dv[j];
    }
  }
  return fmi2OK;
}

EXPORT fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
  (void)c;
  memset(info, 0, sizeof *info);
  return fmi2OK;
}
EXPORT fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
EXPORT fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set_prior,
                                              fmi2Boolean *enter_event_mode,
                                              fmi2Boolean *terminate) {
  (void)c; (void)no_set_prior;
  *enter_event_mode = 0;
  *terminate = 0;
  return fmi2OK;
}
EXPORT fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
  ((Instance *)c)->time = time;
  return fmi2OK;
}
EXPORT fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
  Instance *m = c;
  if (n != FMU_NX) return fmi2Error;
  memcpy(m->x, x, sizeof m->x);
  m->current = 0;
  return fmi2OK;
}
EXPORT fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real xdot[], size_t n) {
  Instance *m = c;
  if (n != FMU_NX) return fmi2Error;
  fmi2Status status = evaluate(m);
  if (status == fmi2OK) memcpy(xdot, m->xdot, sizeof m->xdot);
  return status;
}
EXPORT fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) {
  (void)c; (void)z;
  return n ? fmi2Error : fmi2OK;
}
EXPORT fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
  Instance *m = c;
  if (n != FMU_NX) return fmi2Error;
  memcpy(x, m->x, sizeof m->x);
  return fmi2OK;
}
EXPORT fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominal[], size_t n) {
  (void)c;
  for (size_t i = 0; i < n; ++i) nominal[i] = 1.0;
  return fmi2OK;
}

/* Co-simulation ------------------------------------------------------------------------ */
/* x <- x + h/6 (k1 + 2 k2 + 2 k3 + k4), the inputs held over the step */
static fmi2Status rk4_step(Instance *m, double h) {
  double x0[FMU_NX], k[FMU_NX], sum[FMU_NX];
  static const double weight[4] = {1.0, 2.0, 2.0, 1.0}, advance[4] = {0.5, 0.5, 1.0, 0.0};
  memcpy(x0, m->x, sizeof x0);
  memset(sum, 0, sizeof sum);
  for (int stage = 0; stage < 4; ++stage) {
    m->current = 0;
    fmi2Status status = evaluate(m);
    if (status != fmi2OK) {
      memcpy(m->x, x0, sizeof x0);
      m->current = 0;
      return status;
    }
    memcpy(k, m->xdot, sizeof k);
    for (int i = 0; i < FMU_NX; ++i) {
      sum[i] += weight[stage] * k[i];
      if (stage < 3) m->x[i] = x0[i] + advance[stage] * h * k[i];
    }
  }
  for (int i = 0; i < FMU_NX; ++i) m->x[i] = x0[i] + h / 6.0 * sum[i];
  m->current = 0;
  return fmi2OK;
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
  Instance *m = c;
  (void)no_prior;
  if (m->type != fmi2CoSimulation || h < 0) return fmi2Error;
  int substeps = (int)ceil(h / FMU_CS_SUBSTEP - 1e-9);
  double step = substeps > 0 ? h / substeps : 0.0;
  for (int k = 0; k < substeps; ++k) {
    fmi2Status status = rk4_step(m, step);
    if (status != fmi2OK) {
      say(m, status, "the step's derivatives are not finite; the state is the last good one");
      return status == fmi2Discard ? fmi2Discard : fmi2Error;
    }
    m->time = t + (k + 1) * step;
  }
  m->time = t + h;
  m->last_successful_time = m->time;
  return evaluate(m);
}
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                              size_t n, const fmi2Integer order[],
                                              const fmi2Real value[]) {
  (void)c; (void)vr; (void)order; (void)value;
  return n ? fmi2Error : fmi2OK;  /* canInterpolateInputs="false": inputs are held */
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                               size_t n, const fmi2Integer order[],
                                               fmi2Real value[]) {
  (void)c; (void)vr; (void)order; (void)value;
  return n ? fmi2Error : fmi2OK;  /* maxOutputDerivativeOrder="0" */
}
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
  (void)c;
  if (s != fmi2DoStepStatus) return fmi2Discard;
  *value = fmi2OK;
  return fmi2OK;
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
  if (s != fmi2LastSuccessfulTime) return fmi2Discard;
  *value = ((Instance *)c)->last_successful_time;
  return fmi2OK;
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s,
                                       fmi2Integer *value) {
  (void)c; (void)s; (void)value;
  return fmi2Discard;
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s,
                                       fmi2Boolean *value) {
  (void)c; (void)s; (void)value;
  return fmi2Discard;
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s,
                                      fmi2String *value) {
  (void)c; (void)s; (void)value;
  return fmi2Discard;
}
