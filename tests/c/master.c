/*
 * A co-simulation master in C for two FMI 2.0 Co-Simulation FMUs: a plant and a controller.
 *
 * It knows nothing of the biped: it reads each unpacked FMU's modelDescription.xml (GUID,
 * modelIdentifier, the variables' names, value references, causalities and types), loads
 * binaries/linux64/<modelIdentifier>.so with dlopen, instantiates it with its GUID and the file
 * URI of its resources/ folder, and connects every output of one FMU to the input of the same
 * name and type of the other, by value reference.
 *
 * Stepping: the same sequence as the Rust master (master/src/system.rs, CoSim::exchange and
 * CoSim::step) with a fixed communication step h, t_k = k * h (not accumulated):
 *
 *   initialise: fmi2SetupExperiment(t0 = 0, no tolerance, no stop time) and the set= start values
 *               of the plant, then of the controller; fmi2EnterInitializationMode of the plant,
 *               of the controller; fmi2ExitInitializationMode of the plant, of the controller.
 *   at every t_k: exchange: the plant's connected outputs -> the controller's inputs; the
 *               controller's connected outputs (direct feedthrough: read after its inputs are
 *               set) -> the plant's inputs;
 *               record the row: t_k, every plant output, every controller output;
 *               fmi2DoStep(plant, t_k, h), then fmi2DoStep(controller, t_k, h).
 *   a plant step that returns fmi2Discard with fmi2Terminated true ends the run: the outputs
 *               go to the controller once more and the last row is recorded at the plant's
 *               fmi2LastSuccessfulTime.
 *
 * The CSV has the columns of `biped simulate --out`: time, the plant's outputs (Reals, then
 * Integers, then Booleans, each in modelDescription order), then the controller's (prefixed
 * with "controller." where the name is also a plant output); Reals as %.17g (they read back
 * exactly), Integers and Booleans as integers.
 *
 * Usage: master PLANT_DIR CONTROLLER_DIR [stop=S] [h=H] [out=FILE.csv] [set=NAME=VALUE]...
 *   (*_DIR: an unpacked .fmu; set= gives a plant Real start value.)
 * Prints the connections and a summary line "master: ..." and exits 0 when the run completed
 * (a fall, reported by the plant, is a result too); 1 on any FMI error.
 */
#define _XOPEN_SOURCE 700

#include "fmi2_biped.h"

#include <dlfcn.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- modelDescription.xml ------------------------------------------------ */

enum { T_REAL, T_INTEGER, T_BOOLEAN, T_OTHER };
enum { C_INPUT, C_OUTPUT, C_OTHER };

typedef struct {
    char* name;
    fmi2ValueReference vr;
    int type;
    int causality;
} Var;

typedef struct {
    char* guid;
    char* id;
    Var* vars;
    size_t nvars;
} ModelDescription;

static char* read_file(const char* path) {
    FILE* f = fopen(path, "rb");
    if (!f) return NULL;
    size_t cap = 1 << 16, n = 0;
    char* s = malloc(cap);
    size_t r;
    while (s && (r = fread(s + n, 1, cap - n - 1, f)) > 0) {
        n += r;
        if (cap - n - 1 == 0) {
            char* t = realloc(s, cap *= 2);
            if (!t) { free(s); s = NULL; }
            else s = t;
        }
    }
    fclose(f);
    if (s) s[n] = '\0';
    return s;
}

/* A copy of the XML attribute value [b, e) with the five predefined entities decoded. */
static char* decode(const char* b, const char* e) {
    char* out = malloc((size_t)(e - b) + 1);
    char* o = out;
    if (!out) return NULL;
    static const struct { const char* ent; char c; } ents[] = {
        {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&apos;", '\''}};
    while (b < e) {
        int done = 0;
        if (*b == '&') {
            for (size_t i = 0; i < sizeof ents / sizeof ents[0]; i++) {
                size_t l = strlen(ents[i].ent);
                if ((size_t)(e - b) >= l && strncmp(b, ents[i].ent, l) == 0) {
                    *o++ = ents[i].c;
                    b += l;
                    done = 1;
                    break;
                }
            }
        }
        if (!done) *o++ = *b++;
    }
    *o = '\0';
    return out;
}

/* The value of attribute `name` in the start tag beginning at `tag` (up to its '>'), or NULL. */
static char* attr(const char* tag, const char* name) {
    size_t l = strlen(name);
    const char* p = tag;
    while (*p && *p != '>') {
        if ((p[-1] == ' ' || p[-1] == '\t' || p[-1] == '\n' || p[-1] == '\r') && strncmp(p, name, l) == 0) {
            const char* q = p + l;
            while (*q == ' ') q++;
            if (*q == '=') {
                q++;
                while (*q == ' ') q++;
                char quote = *q;
                if (quote == '"' || quote == '\'') {
                    const char* e = strchr(q + 1, quote);
                    if (e) return decode(q + 1, e);
                }
            }
        }
        if (*p == '"' || *p == '\'') { /* skip a quoted value */
            const char* e = strchr(p + 1, *p);
            if (!e) return NULL;
            p = e;
        }
        p++;
    }
    return NULL;
}

/* The next start tag after p (skipping comments, processing instructions and end tags). */
static const char* next_tag(const char* p) {
    while ((p = strchr(p, '<')) != NULL) {
        if (strncmp(p, "<!--", 4) == 0) {
            p = strstr(p, "-->");
            if (!p) return NULL;
        } else if (p[1] != '/' && p[1] != '?' && p[1] != '!') {
            return p;
        }
        p++;
    }
    return NULL;
}

static int tag_is(const char* tag, const char* name) {
    size_t l = strlen(name);
    return strncmp(tag + 1, name, l) == 0 && (tag[1 + l] == ' ' || tag[1 + l] == '>' || tag[1 + l] == '/' || tag[1 + l] == '\n' ||
                                             tag[1 + l] == '\t' || tag[1 + l] == '\r');
}

static int read_model_description(const char* dir, ModelDescription* md) {
    char path[PATH_MAX];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    char* xml = read_file(path);
    if (!xml) { fprintf(stderr, "master: cannot read %s\n", path); return 0; }
    memset(md, 0, sizeof *md);
    size_t cap = 0;
    Var* cur = NULL;
    for (const char* t = next_tag(xml); t; t = next_tag(t + 1)) {
        if (tag_is(t, "fmiModelDescription")) md->guid = attr(t, "guid");
        else if (tag_is(t, "CoSimulation")) md->id = attr(t, "modelIdentifier");
        else if (tag_is(t, "ScalarVariable")) {
            if (md->nvars == cap) {
                Var* v = realloc(md->vars, (cap = cap ? 2 * cap : 64) * sizeof *v);
                if (!v) { free(xml); return 0; }
                md->vars = v;
            }
            cur = &md->vars[md->nvars++];
            cur->name = attr(t, "name");
            char* vr = attr(t, "valueReference");
            char* ca = attr(t, "causality");
            if (!cur->name || !vr) { fprintf(stderr, "master: %s: ScalarVariable without name or valueReference\n", path); free(xml); return 0; }
            cur->vr = (fmi2ValueReference)strtoul(vr, NULL, 10);
            cur->causality = !ca ? C_OTHER : strcmp(ca, "input") == 0 ? C_INPUT : strcmp(ca, "output") == 0 ? C_OUTPUT : C_OTHER;
            cur->type = T_OTHER;
            free(vr);
            free(ca);
        } else if (cur && tag_is(t, "Real")) { cur->type = T_REAL; cur = NULL; }
        else if (cur && tag_is(t, "Integer")) { cur->type = T_INTEGER; cur = NULL; }
        else if (cur && tag_is(t, "Boolean")) { cur->type = T_BOOLEAN; cur = NULL; }
        else if (cur && (tag_is(t, "String") || tag_is(t, "Enumeration"))) { cur->type = T_OTHER; cur = NULL; }
    }
    free(xml);
    if (!md->guid || !md->id) { fprintf(stderr, "master: %s: no guid or no CoSimulation modelIdentifier\n", path); return 0; }
    return 1;
}

static const Var* find_var(const ModelDescription* md, const char* name) {
    for (size_t i = 0; i < md->nvars; i++)
        if (strcmp(md->vars[i].name, name) == 0) return &md->vars[i];
    return NULL;
}

/* ---- one FMU -------------------------------------------------------------- */

typedef struct {
    __typeof__(fmi2Instantiate)* Instantiate;
    __typeof__(fmi2FreeInstance)* FreeInstance;
    __typeof__(fmi2SetupExperiment)* SetupExperiment;
    __typeof__(fmi2EnterInitializationMode)* EnterInitializationMode;
    __typeof__(fmi2ExitInitializationMode)* ExitInitializationMode;
    __typeof__(fmi2Terminate)* Terminate;
    __typeof__(fmi2GetReal)* GetReal;
    __typeof__(fmi2GetInteger)* GetInteger;
    __typeof__(fmi2GetBoolean)* GetBoolean;
    __typeof__(fmi2SetReal)* SetReal;
    __typeof__(fmi2SetInteger)* SetInteger;
    __typeof__(fmi2SetBoolean)* SetBoolean;
    __typeof__(fmi2DoStep)* DoStep;
    __typeof__(fmi2GetRealStatus)* GetRealStatus;
    __typeof__(fmi2GetBooleanStatus)* GetBooleanStatus;
} Functions;

/* The value references of one FMU's outputs of each type, and a buffer for their values. */
typedef struct {
    size_t n[3];
    fmi2ValueReference* vr[3];
    const char** name[3];
    fmi2Real* real;
    fmi2Integer* integer;
    fmi2Boolean* boolean;
} Outputs;

typedef struct {
    const char* label;
    ModelDescription md;
    void* lib;
    Functions f;
    fmi2Component c;
    Outputs out;
} Unit;

/* Connections of one type from one FMU's outputs to the other's inputs. */
typedef struct {
    size_t n;
    fmi2ValueReference *src, *dst;
} Links;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category, fmi2String format, ...) {
    (void)env;
    if (status == fmi2OK) return;
    char buf[4096];
    va_list ap;
    va_start(ap, format);
    vsnprintf(buf, sizeof buf, format, ap);
    va_end(ap);
    fprintf(stderr, "[%s] status %u %s: %s\n", instance ? instance : "?", status, category ? category : "?", buf);
}

static int load(Unit* u, const char* dir, const char* label) {
    u->label = label;
    if (!read_model_description(dir, &u->md)) return 0;
    char path[2 * PATH_MAX + 64], real_dir[PATH_MAX];
    if (!realpath(dir, real_dir)) { fprintf(stderr, "master: %s: no such directory\n", dir); return 0; }
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", real_dir, u->md.id);
    u->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!u->lib) { fprintf(stderr, "master: dlopen %s: %s\n", path, dlerror()); return 0; }
    void* p;
    int ok = 1;
    /* POSIX: a dlsym result converts to a function pointer; memcpy keeps ISO C quiet. */
#define RESOLVE(name)                                                                             \
    p = dlsym(u->lib, "fmi2" #name);                                                              \
    if (!p) { fprintf(stderr, "master: %s has no symbol fmi2" #name "\n", path); ok = 0; }        \
    memcpy(&u->f.name, &p, sizeof p);
    RESOLVE(Instantiate) RESOLVE(FreeInstance) RESOLVE(SetupExperiment) RESOLVE(EnterInitializationMode)
    RESOLVE(ExitInitializationMode) RESOLVE(Terminate) RESOLVE(GetReal) RESOLVE(GetInteger) RESOLVE(GetBoolean)
    RESOLVE(SetReal) RESOLVE(SetInteger) RESOLVE(SetBoolean) RESOLVE(DoStep) RESOLVE(GetRealStatus) RESOLVE(GetBooleanStatus)
#undef RESOLVE
    if (!ok) return 0;
    /* fmuResourceLocation: file:// URI of resources/, percent-encoded as the Rust importer does */
    char uri[3 * (PATH_MAX + 16) + 16] = "file://", res[PATH_MAX + 16];
    snprintf(res, sizeof res, "%s/resources", real_dir);
    char* o = uri + strlen(uri);
    for (const unsigned char* s = (const unsigned char*)res; *s; s++) {
        if ((*s >= 'A' && *s <= 'Z') || (*s >= 'a' && *s <= 'z') || (*s >= '0' && *s <= '9') || strchr("/-_.~", *s)) *o++ = (char)*s;
        else o += sprintf(o, "%%%02X", *s);
    }
    *o = '\0';
    static const fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    u->c = u->f.Instantiate(label, fmi2CoSimulation, u->md.guid, uri, &cb, fmi2False, fmi2False);
    if (!u->c) { fprintf(stderr, "master: fmi2Instantiate of %s (%s) failed\n", label, path); return 0; }
    /* the outputs, by type, in modelDescription order */
    for (int t = 0; t < 3; t++) {
        u->out.vr[t] = calloc(u->md.nvars + 1, sizeof(fmi2ValueReference));
        u->out.name[t] = calloc(u->md.nvars + 1, sizeof(const char*));
        for (size_t i = 0; i < u->md.nvars; i++) {
            const Var* v = &u->md.vars[i];
            if (v->causality == C_OUTPUT && v->type == t) {
                u->out.vr[t][u->out.n[t]] = v->vr;
                u->out.name[t][u->out.n[t]++] = v->name;
            }
        }
    }
    u->out.real = calloc(u->out.n[T_REAL] + 1, sizeof(fmi2Real));
    u->out.integer = calloc(u->out.n[T_INTEGER] + 1, sizeof(fmi2Integer));
    u->out.boolean = calloc(u->out.n[T_BOOLEAN] + 1, sizeof(fmi2Boolean));
    return 1;
}

/* Every output of `a` that is an input of the same name and type of `b`, in a's order. */
static void connect(const Unit* a, const Unit* b, Links links[3]) {
    for (int t = 0; t < 3; t++) {
        links[t].n = 0;
        links[t].src = calloc(a->md.nvars + 1, sizeof(fmi2ValueReference));
        links[t].dst = calloc(a->md.nvars + 1, sizeof(fmi2ValueReference));
    }
    for (size_t i = 0; i < a->md.nvars; i++) {
        const Var* v = &a->md.vars[i];
        if (v->causality != C_OUTPUT || v->type == T_OTHER) continue;
        const Var* d = find_var(&b->md, v->name);
        if (!d || d->causality != C_INPUT) continue;
        if (d->type != v->type) { fprintf(stderr, "master: %s.%s and %s.%s differ in type: not connected\n", a->label, v->name, b->label, d->name); continue; }
        Links* l = &links[v->type];
        l->src[l->n] = v->vr;
        l->dst[l->n++] = d->vr;
        printf("connect %s.%s -> %s.%s\n", a->label, v->name, b->label, d->name);
    }
}

static int ok(const Unit* u, fmi2Status s, const char* what) {
    if (s == fmi2OK || s == fmi2Warning) return 1;
    fprintf(stderr, "master: %s of %s returned status %u\n", what, u->label, s);
    return 0;
}

/* Copies a's connected outputs to b's inputs. */
static int transfer(const Unit* a, const Unit* b, const Links l[3]) {
    fmi2Real r[512];
    fmi2Integer n[512];
    fmi2Boolean z[512];
    if (l[T_REAL].n > 512 || l[T_INTEGER].n > 512 || l[T_BOOLEAN].n > 512) return 0;
    if (l[T_REAL].n && !(ok(a, a->f.GetReal(a->c, l[T_REAL].src, l[T_REAL].n, r), "fmi2GetReal") &&
                         ok(b, b->f.SetReal(b->c, l[T_REAL].dst, l[T_REAL].n, r), "fmi2SetReal"))) return 0;
    if (l[T_INTEGER].n && !(ok(a, a->f.GetInteger(a->c, l[T_INTEGER].src, l[T_INTEGER].n, n), "fmi2GetInteger") &&
                            ok(b, b->f.SetInteger(b->c, l[T_INTEGER].dst, l[T_INTEGER].n, n), "fmi2SetInteger"))) return 0;
    if (l[T_BOOLEAN].n && !(ok(a, a->f.GetBoolean(a->c, l[T_BOOLEAN].src, l[T_BOOLEAN].n, z), "fmi2GetBoolean") &&
                            ok(b, b->f.SetBoolean(b->c, l[T_BOOLEAN].dst, l[T_BOOLEAN].n, z), "fmi2SetBoolean"))) return 0;
    return 1;
}

static int read_outputs(Unit* u) {
    Outputs* o = &u->out;
    return (!o->n[T_REAL] || ok(u, u->f.GetReal(u->c, o->vr[T_REAL], o->n[T_REAL], o->real), "fmi2GetReal")) &&
           (!o->n[T_INTEGER] || ok(u, u->f.GetInteger(u->c, o->vr[T_INTEGER], o->n[T_INTEGER], o->integer), "fmi2GetInteger")) &&
           (!o->n[T_BOOLEAN] || ok(u, u->f.GetBoolean(u->c, o->vr[T_BOOLEAN], o->n[T_BOOLEAN], o->boolean), "fmi2GetBoolean"));
}

static void write_header(FILE* f, const Unit* plant, const Unit* ctrl) {
    fputs("time", f);
    for (int t = 0; t < 3; t++)
        for (size_t i = 0; i < plant->out.n[t]; i++) fprintf(f, ",%s", plant->out.name[t][i]);
    for (int t = 0; t < 3; t++)
        for (size_t i = 0; i < ctrl->out.n[t]; i++) {
            const Var* v = find_var(&plant->md, ctrl->out.name[t][i]);
            fprintf(f, ",%s%s", v && v->causality == C_OUTPUT ? "controller." : "", ctrl->out.name[t][i]);
        }
    fputc('\n', f);
}

static int write_row(FILE* f, double t, Unit* plant, Unit* ctrl) {
    if (!read_outputs(plant) || !read_outputs(ctrl)) return 0;
    if (!f) return 1;
    fprintf(f, "%.17g", t);
    const Unit* us[2] = {plant, ctrl};
    for (int k = 0; k < 2; k++) {
        const Outputs* o = &us[k]->out;
        for (size_t i = 0; i < o->n[T_REAL]; i++) fprintf(f, ",%.17g", o->real[i]);
        for (size_t i = 0; i < o->n[T_INTEGER]; i++) fprintf(f, ",%d", o->integer[i]);
        for (size_t i = 0; i < o->n[T_BOOLEAN]; i++) fprintf(f, ",%d", o->boolean[i] != 0);
    }
    fputc('\n', f);
    return 1;
}

static double output_real(const Unit* u, const char* name, double fallback) {
    for (size_t i = 0; i < u->out.n[T_REAL]; i++)
        if (strcmp(u->out.name[T_REAL][i], name) == 0) return u->out.real[i];
    return fallback;
}

static long output_integer(const Unit* u, const char* name, long fallback) {
    for (size_t i = 0; i < u->out.n[T_INTEGER]; i++)
        if (strcmp(u->out.name[T_INTEGER][i], name) == 0) return u->out.integer[i];
    for (size_t i = 0; i < u->out.n[T_BOOLEAN]; i++)
        if (strcmp(u->out.name[T_BOOLEAN][i], name) == 0) return u->out.boolean[i] != 0;
    return fallback;
}

#define MAX_SET 64

int main(int argc, char** argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s PLANT_DIR CONTROLLER_DIR [stop=S] [h=H] [out=FILE.csv] [set=NAME=VALUE]...\n", argv[0]);
        return 2;
    }
    double stop = 10.0, h = 1e-3;
    const char* out_path = NULL;
    const char* set_name[MAX_SET];
    double set_value[MAX_SET];
    int nset = 0;
    for (int i = 3; i < argc; i++) {
        char* a = argv[i];
        if (strncmp(a, "stop=", 5) == 0) stop = strtod(a + 5, NULL);
        else if (strncmp(a, "h=", 2) == 0) h = strtod(a + 2, NULL);
        else if (strncmp(a, "out=", 4) == 0) out_path = a + 4;
        else if (strncmp(a, "set=", 4) == 0 && nset < MAX_SET && strchr(a + 4, '=')) {
            char* eq = strchr(a + 4, '=');
            *eq = '\0';
            set_name[nset] = a + 4;
            set_value[nset++] = strtod(eq + 1, NULL);
        } else { fprintf(stderr, "master: unknown argument %s\n", a); return 2; }
    }
    if (!(h > 0.0 && isfinite(h) && stop >= 0.0 && isfinite(stop))) { fprintf(stderr, "master: bad h or stop\n"); return 2; }

    Unit plant, ctrl;
    memset(&plant, 0, sizeof plant);
    memset(&ctrl, 0, sizeof ctrl);
    if (!load(&plant, argv[1], "plant") || !load(&ctrl, argv[2], "controller")) return 1;
    Links to_ctrl[3], to_plant[3];
    connect(&plant, &ctrl, to_ctrl);
    connect(&ctrl, &plant, to_plant);

    /* initialise, in the Rust master's order */
    Unit* us[2] = {&plant, &ctrl};
    for (int k = 0; k < 2; k++) {
        if (!ok(us[k], us[k]->f.SetupExperiment(us[k]->c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment")) return 1;
    }
    for (int i = 0; i < nset; i++) {
        const Var* v = find_var(&plant.md, set_name[i]);
        if (!v || v->type != T_REAL) { fprintf(stderr, "master: the plant has no Real %s\n", set_name[i]); return 2; }
        if (!ok(&plant, plant.f.SetReal(plant.c, &v->vr, 1, &set_value[i]), "fmi2SetReal of a start value")) return 1;
    }
    for (int k = 0; k < 2; k++)
        if (!ok(us[k], us[k]->f.EnterInitializationMode(us[k]->c), "fmi2EnterInitializationMode")) return 1;
    for (int k = 0; k < 2; k++)
        if (!ok(us[k], us[k]->f.ExitInitializationMode(us[k]->c), "fmi2ExitInitializationMode")) return 1;

    FILE* f = NULL;
    if (out_path) {
        f = fopen(out_path, "w");
        if (!f) { fprintf(stderr, "master: cannot write %s\n", out_path); return 1; }
        write_header(f, &plant, &ctrl);
    }
    long n = lround(stop / h), k = 0;
    double t_end = 0.0;
    int terminated = 0;
    for (k = 0;; k++) {
        double t = (double)k * h;
        if (!transfer(&plant, &ctrl, to_ctrl) || !transfer(&ctrl, &plant, to_plant)) return 1;
        if (!write_row(f, t, &plant, &ctrl)) return 1;
        t_end = t;
        if (k == n) break;
        fmi2Status s = plant.f.DoStep(plant.c, t, h, fmi2True);
        if (s == fmi2Discard) {
            fmi2Boolean term = fmi2False;
            if (!ok(&plant, plant.f.GetBooleanStatus(plant.c, fmi2Terminated, &term), "fmi2GetBooleanStatus") || !term) return 1;
            if (!ok(&plant, plant.f.GetRealStatus(plant.c, fmi2LastSuccessfulTime, &t_end), "fmi2GetRealStatus")) return 1;
            terminated = 1;
            k++;
            break;
        }
        if (!ok(&plant, s, "fmi2DoStep")) return 1;
        if (!ok(&ctrl, ctrl.f.DoStep(ctrl.c, t, h, fmi2True), "fmi2DoStep")) return 1;
    }
    if (terminated) { /* the plant's state at its last successful time, to the controller, and the last row */
        if (!transfer(&plant, &ctrl, to_ctrl) || !write_row(f, t_end, &plant, &ctrl)) return 1;
    }
    if (f && fclose(f) != 0) { fprintf(stderr, "master: writing %s failed\n", out_path); return 1; }
    printf("master: %ld communication steps, t_end = %.17g, terminated %d, step %ld, fallen %ld, hip_y %.6f\n", k, t_end, terminated,
           output_integer(&plant, "step", -1), output_integer(&plant, "fallen", -1), output_real(&plant, "hip_y", NAN));
    for (int j = 0; j < 2; j++) {
        us[j]->f.Terminate(us[j]->c);
        us[j]->f.FreeInstance(us[j]->c);
    }
    return 0;
}
