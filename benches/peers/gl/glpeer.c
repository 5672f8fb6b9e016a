/* glpeer: shadelab's llvmpipe peer for scripts/bench.sh.
 *
 * Renders one OBJ mesh with Phong or Gouraud shading through desktop OpenGL
 * 3.3 core on Mesa's llvmpipe, headless (EGL surfaceless platform, an FBO
 * with RGBA8 colour and 24-bit depth), by the conventions of shadelab's
 * docs (camera, shading equation, sRGB encoding). Prints one JSON line of
 * timings on stdout; `--out FILE.ppm` writes the last frame.
 *
 * A frame is glClear + one indexed draw call + glFinish. The mesh, the
 * program and the uniforms are set up once, outside the timed frames.
 */
#define _POSIX_C_SOURCE 200809L
#define GL_GLEXT_PROTOTYPES 1
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/glcorearb.h>

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static void die(const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    fputs("glpeer: error: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    exit(2);
}

static void *xalloc(void *p, size_t n) {
    p = realloc(p, n ? n : 1);
    if (!p)
        die("out of memory");
    return p;
}

typedef struct { double x, y, z; } vec3;

static vec3 sub(vec3 a, vec3 b) { return (vec3){a.x - b.x, a.y - b.y, a.z - b.z}; }
static double dot(vec3 a, vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static vec3 cross(vec3 a, vec3 b) {
    return (vec3){a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
static vec3 unit(vec3 a) {
    double l = sqrt(dot(a, a));
    return l > 0 ? (vec3){a.x / l, a.y / l, a.z / l} : a;
}

/* ------------------------------------------------------------ options */

typedef struct {
    const char *obj, *out;
    int width, height, frames, warmup, gouraud, require_llvmpipe;
    vec3 eye, target, up, light_dir, light_color, albedo;
    double fov, near, far, ambient, kd, ks, shininess;
} Opts;

static double num(const char *key, const char *s) {
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !isfinite(v))
        die("%s: '%s' is not a number", key, s);
    return v;
}

static int count(const char *key, const char *s, int min) {
    double v = num(key, s);
    if (v != floor(v) || v < min || v > 1e6)
        die("%s: '%s' must be an integer >= %d", key, s, min);
    return (int)v;
}

static vec3 triple(const char *key, const char *s) {
    double v[3];
    char buf[256];
    if (strlen(s) >= sizeof buf)
        die("%s: value too long", key);
    strcpy(buf, s);
    char *save = NULL, *tok = strtok_r(buf, ",", &save);
    for (int i = 0; i < 3; i++) {
        if (!tok)
            die("%s: '%s' is not x,y,z", key, s);
        v[i] = num(key, tok);
        tok = strtok_r(NULL, ",", &save);
    }
    if (tok)
        die("%s: '%s' is not x,y,z", key, s);
    return (vec3){v[0], v[1], v[2]};
}

static const char *USAGE =
    "usage: glpeer --obj FILE.obj [--mode phong|gouraud] [--width W] [--height H]\n"
    "              [--eye x,y,z] [--target x,y,z] [--up x,y,z] [--fov DEG] [--near N] [--far F]\n"
    "              [--light-dir x,y,z] [--light-color r,g,b] [--albedo r,g,b] [--ambient A]\n"
    "              [--kd K] [--ks K] [--shininess S] [--frames N] [--warmup N]\n"
    "              [--out FILE.ppm] [--require-llvmpipe]\n"
    "Defaults as in shadelab: 512x512, eye 0,0,3, fov 45, light-dir 1,1,1, albedo 0.8,0.2,0.2,\n"
    "ambient 0.05, kd 1, ks 0.5, shininess 64; frames 50, warmup 5. LP_NUM_THREADS sets\n"
    "llvmpipe's thread count.\n";

static Opts parse(int argc, char **argv) {
    Opts o = {
        .width = 512, .height = 512, .frames = 50, .warmup = 5,
        .eye = {0, 0, 3}, .target = {0, 0, 0}, .up = {0, 1, 0},
        .light_dir = {1, 1, 1}, .light_color = {1, 1, 1}, .albedo = {0.8, 0.2, 0.2},
        .fov = 45, .near = 0.1, .far = 100, .ambient = 0.05, .kd = 1, .ks = 0.5, .shininess = 64,
    };
    for (int i = 1; i < argc; i++) {
        char key[64];
        const char *a = argv[i], *val = NULL, *eq = strchr(a, '=');
        if (eq && (size_t)(eq - a) < sizeof key) {
            memcpy(key, a, (size_t)(eq - a));
            key[eq - a] = 0;
            val = eq + 1;
        } else {
            snprintf(key, sizeof key, "%s", a);
        }
        if (!strcmp(key, "-h") || !strcmp(key, "--help")) {
            fputs(USAGE, stdout);
            exit(0);
        }
        if (!strcmp(key, "--require-llvmpipe")) {
            o.require_llvmpipe = 1;
            continue;
        }
        if (!val) {
            if (i + 1 >= argc)
                die("%s needs a value", key);
            val = argv[++i];
        }
#define IS(k) (!strcmp(key, k))
        if (IS("--obj")) o.obj = val;
        else if (IS("--out")) o.out = val;
        else if (IS("--mode")) {
            if (!strcmp(val, "gouraud")) o.gouraud = 1;
            else if (!strcmp(val, "phong")) o.gouraud = 0;
            else die("--mode: '%s' is not phong or gouraud", val);
        }
        else if (IS("--width")) o.width = count(key, val, 1);
        else if (IS("--height")) o.height = count(key, val, 1);
        else if (IS("--frames")) o.frames = count(key, val, 1);
        else if (IS("--warmup")) o.warmup = count(key, val, 0);
        else if (IS("--eye")) o.eye = triple(key, val);
        else if (IS("--target")) o.target = triple(key, val);
        else if (IS("--up")) o.up = triple(key, val);
        else if (IS("--light-dir")) o.light_dir = triple(key, val);
        else if (IS("--light-color")) o.light_color = triple(key, val);
        else if (IS("--albedo")) o.albedo = triple(key, val);
        else if (IS("--fov")) o.fov = num(key, val);
        else if (IS("--near")) o.near = num(key, val);
        else if (IS("--far")) o.far = num(key, val);
        else if (IS("--ambient")) o.ambient = num(key, val);
        else if (IS("--kd")) o.kd = num(key, val);
        else if (IS("--ks")) o.ks = num(key, val);
        else if (IS("--shininess")) o.shininess = num(key, val);
        else die("unknown option %s (see --help)", key);
#undef IS
    }
    if (!o.obj)
        die("--obj FILE is required (see --help)");
    if (!(o.fov > 0 && o.fov < 180) || !(o.near > 0 && o.far > o.near))
        die("need 0 < fov < 180 and 0 < near < far");
    if (dot(o.light_dir, o.light_dir) == 0)
        die("--light-dir must not be zero");
    return o;
}

/* ------------------------------------------------------------ OBJ */

/* One GPU vertex per distinct (position index, normal index) pair; a
 * corner without a normal index uses the area-weighted normal of its
 * position (normal index -1). Polygons are fans from their first corner. */
typedef struct {
    float *verts; /* x y z nx ny nz */
    uint32_t *idx;
    int nverts, ntri;
} Mesh;

typedef struct { int *v; int n, cap; } IntVec;

static void push(IntVec *a, int x) {
    if (a->n == a->cap) {
        a->cap = a->cap ? a->cap * 2 : 1024;
        a->v = xalloc(a->v, (size_t)a->cap * sizeof(int));
    }
    a->v[a->n++] = x;
}

typedef struct { double *v; int n, cap; } DblVec;

static void push3(DblVec *a, double x, double y, double z) {
    if (a->n + 3 > a->cap) {
        a->cap = a->cap ? a->cap * 2 : 3072;
        a->v = xalloc(a->v, (size_t)a->cap * sizeof(double));
    }
    a->v[a->n++] = x;
    a->v[a->n++] = y;
    a->v[a->n++] = z;
}

/* 1-based or negative (relative) OBJ index -> 0-based, or die. */
static int obj_index(long i, int defined, int line, const char *what) {
    long k = i > 0 ? i - 1 : defined + i;
    if (i == 0 || k < 0 || k >= defined)
        die("OBJ line %d: %s index %ld out of range", line, what, i);
    return (int)k;
}

static Mesh load_obj(const char *path) {
    FILE *f = fopen(path, "r");
    if (!f)
        die("cannot open '%s': %s", path, strerror(errno));
    DblVec pos = {0}, nrm = {0};
    IntVec corners = {0}; /* (pos, nrm) pairs, three per triangle */
    int ntex = 0, line = 0;
    char *buf = NULL;
    size_t cap = 0;
    while (getline(&buf, &cap, f) > 0) {
        line++;
        char *s = buf, *end;
        while (*s == ' ' || *s == '\t')
            s++;
        if (s[0] == 'v' && (s[1] == ' ' || s[1] == '\t')) {
            double x = strtod(s + 2, &end), y = strtod(end, &end), z = strtod(end, &end);
            push3(&pos, x, y, z);
        } else if (s[0] == 'v' && s[1] == 'n' && (s[2] == ' ' || s[2] == '\t')) {
            double x = strtod(s + 3, &end), y = strtod(end, &end), z = strtod(end, &end);
            push3(&nrm, x, y, z);
        } else if (s[0] == 'v' && s[1] == 't' && (s[2] == ' ' || s[2] == '\t')) {
            ntex++;
        } else if (s[0] == 'f' && (s[1] == ' ' || s[1] == '\t')) {
            int fp[3], fn[3], k = 0;
            s++;
            for (;;) {
                long vi = strtol(s, &end, 10), ti = 0, ni = 0;
                if (end == s)
                    break;
                s = end;
                if (*s == '/') {
                    s++;
                    if (*s != '/') {
                        ti = strtol(s, &end, 10);
                        s = end;
                        obj_index(ti, ntex, line, "texture");
                    }
                    if (*s == '/') {
                        s++;
                        ni = strtol(s, &end, 10);
                        if (end == s)
                            die("OBJ line %d: bad face corner", line);
                        s = end;
                    }
                }
                int p = obj_index(vi, pos.n / 3, line, "position");
                int n = ni ? obj_index(ni, nrm.n / 3, line, "normal") : -1;
                if (k < 2) {
                    fp[k] = p, fn[k] = n;
                } else { /* fan: (c0, c[k-1], c[k]) */
                    push(&corners, fp[0]), push(&corners, fn[0]);
                    push(&corners, fp[1]), push(&corners, fn[1]);
                    push(&corners, p), push(&corners, n);
                    fp[1] = p, fn[1] = n;
                }
                k++;
            }
            if (k < 3)
                die("OBJ line %d: a face needs at least 3 corners", line);
        }
    }
    free(buf);
    fclose(f);
    int ncorner = corners.n / 2, npos = pos.n / 3;
    if (ncorner == 0)
        die("'%s' has no faces", path);

    /* Area-weighted normals (double), for corners without a normal. */
    double *area = NULL;
    for (int c = 0; c < ncorner && !area; c++)
        if (corners.v[2 * c + 1] < 0)
            area = xalloc(NULL, (size_t)pos.n * sizeof(double));
    if (area) {
        memset(area, 0, (size_t)pos.n * sizeof(double));
        for (int c = 0; c < ncorner; c += 3) {
            int i0 = corners.v[2 * c], i1 = corners.v[2 * c + 2], i2 = corners.v[2 * c + 4];
            vec3 p0 = {pos.v[3 * i0], pos.v[3 * i0 + 1], pos.v[3 * i0 + 2]};
            vec3 p1 = {pos.v[3 * i1], pos.v[3 * i1 + 1], pos.v[3 * i1 + 2]};
            vec3 p2 = {pos.v[3 * i2], pos.v[3 * i2 + 1], pos.v[3 * i2 + 2]};
            vec3 fc = cross(sub(p1, p0), sub(p2, p0));
            int ids[3] = {i0, i1, i2};
            for (int k = 0; k < 3; k++) {
                area[3 * ids[k]] += fc.x;
                area[3 * ids[k] + 1] += fc.y;
                area[3 * ids[k] + 2] += fc.z;
            }
        }
    }

    /* Dedupe (pos, nrm) pairs with an open-addressing table. */
    size_t tcap = 1;
    while (tcap < (size_t)ncorner * 2)
        tcap <<= 1;
    int64_t *keys = xalloc(NULL, tcap * sizeof(int64_t));
    uint32_t *vals = xalloc(NULL, tcap * sizeof(uint32_t));
    for (size_t i = 0; i < tcap; i++)
        keys[i] = -1;
    Mesh m = {0};
    m.ntri = ncorner / 3;
    m.idx = xalloc(NULL, (size_t)ncorner * sizeof(uint32_t));
    m.verts = xalloc(NULL, (size_t)ncorner * 6 * sizeof(float));
    for (int c = 0; c < ncorner; c++) {
        int p = corners.v[2 * c], n = corners.v[2 * c + 1];
        int64_t key = (int64_t)p * ((int64_t)nrm.n / 3 + 1) + (n + 1);
        size_t h = (size_t)((uint64_t)key * 0x9E3779B97F4A7C15ull) & (tcap - 1);
        while (keys[h] != -1 && keys[h] != key)
            h = (h + 1) & (tcap - 1);
        if (keys[h] == -1) {
            keys[h] = key;
            vals[h] = (uint32_t)m.nverts;
            float *v = m.verts + 6 * (size_t)m.nverts++;
            vec3 nv = n >= 0 ? (vec3){nrm.v[3 * n], nrm.v[3 * n + 1], nrm.v[3 * n + 2]}
                             : unit((vec3){area[3 * p], area[3 * p + 1], area[3 * p + 2]});
            v[0] = (float)pos.v[3 * p], v[1] = (float)pos.v[3 * p + 1], v[2] = (float)pos.v[3 * p + 2];
            v[3] = (float)nv.x, v[4] = (float)nv.y, v[5] = (float)nv.z;
        }
        m.idx[c] = vals[h];
    }
    fprintf(stderr, "glpeer: %s: %d positions, %d triangles, %d GPU vertices, normals %s\n", path, npos,
            m.ntri, m.nverts, area ? "area-weighted where missing" : "from the OBJ");
    free(keys), free(vals), free(area), free(pos.v), free(nrm.v), free(corners.v);
    return m;
}

/* ------------------------------------------------------------ camera */

/* Column-major P * V (gluPerspective * gluLookAt) in double. */
static void mvp_matrix(const Opts *o, double out[16]) {
    vec3 f = unit(sub(o->target, o->eye));
    vec3 s = unit(cross(f, o->up));
    vec3 u = cross(s, f);
    double v[16] = {s.x, u.x, -f.x, 0, s.y, u.y, -f.y, 0, s.z, u.z, -f.z, 0,
                    -dot(s, o->eye), -dot(u, o->eye), dot(f, o->eye), 1};
    double t = 1.0 / tan(o->fov * 3.14159265358979323846 / 360.0), aspect = (double)o->width / o->height;
    double n = o->near, fa = o->far;
    double p[16] = {t / aspect, 0, 0, 0, 0, t, 0, 0, 0, 0, (fa + n) / (n - fa), -1,
                    0, 0, 2 * fa * n / (n - fa), 0};
    for (int c = 0; c < 4; c++)
        for (int r = 0; r < 4; r++) {
            double acc = 0;
            for (int k = 0; k < 4; k++)
                acc += p[k * 4 + r] * v[c * 4 + k];
            out[c * 4 + r] = acc;
        }
}

/* ------------------------------------------------------------ shaders */

/* The shading equation of shadelab's conventions (linear light, world space,
 * local viewer, white Phong specular); the model matrix is the identity. */
static const char *SHADE =
    "uniform vec3 eye, light_dir, light_color, albedo;\n"
    "uniform float ambient, kd, ks, shininess;\n"
    "vec3 shade(vec3 p, vec3 n) {\n"
    "  vec3 v = normalize(eye - p);\n"
    "  float ndl = dot(n, light_dir);\n"
    "  vec3 diffuse = kd * albedo * max(0.0, ndl);\n"
    "  float spec = 0.0;\n"
    "  if (ndl > 0.0) {\n"
    "    vec3 r = 2.0 * ndl * n - light_dir;\n"
    "    spec = ks * pow(max(0.0, dot(r, v)), shininess);\n"
    "  }\n"
    "  return clamp(ambient * albedo + light_color * (diffuse + vec3(spec)), 0.0, 1.0);\n"
    "}\n";

static const char *VERT =
    "layout(location = 0) in vec3 pos;\n"
    "layout(location = 1) in vec3 nrm;\n"
    "uniform mat4 mvp;\n"
    "#ifdef GOURAUD\n"
    "out vec3 colour;\n"
    "#else\n"
    "out vec3 wpos;\n"
    "out vec3 wnrm;\n"
    "#endif\n"
    "void main() {\n"
    "  gl_Position = mvp * vec4(pos, 1.0);\n"
    "#ifdef GOURAUD\n"
    "  colour = shade(pos, normalize(nrm));\n"
    "#else\n"
    "  wpos = pos;\n"
    "  wnrm = normalize(nrm);\n"
    "#endif\n"
    "}\n";

/* Exact piecewise sRGB; the RGBA8 target stores round(encoded * 255). */
static const char *FRAG =
    "#ifdef GOURAUD\n"
    "in vec3 colour;\n"
    "#else\n"
    "in vec3 wpos;\n"
    "in vec3 wnrm;\n"
    "#endif\n"
    "layout(location = 0) out vec4 frag;\n"
    "void main() {\n"
    "#ifdef GOURAUD\n"
    "  vec3 c = clamp(colour, 0.0, 1.0);\n"
    "#else\n"
    "  vec3 c = shade(wpos, normalize(wnrm));\n"
    "#endif\n"
    "  vec3 hi = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;\n"
    "  frag = vec4(mix(hi, 12.92 * c, lessThan(c, vec3(0.0031308))), 1.0);\n"
    "}\n";

static GLuint shader(GLenum type, const char *defs, const char *body) {
    const char *src[4] = {"#version 330 core\n", defs, SHADE, body};
    GLuint s = glCreateShader(type);
    glShaderSource(s, 4, src, NULL);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[4096];
        glGetShaderInfoLog(s, sizeof log, NULL, log);
        die("shader compile failed:\n%s", log);
    }
    return s;
}

/* ------------------------------------------------------------ EGL */

static EGLDisplay egl_init(void) {
    PFNEGLGETPLATFORMDISPLAYEXTPROC get_display =
        (PFNEGLGETPLATFORMDISPLAYEXTPROC)eglGetProcAddress("eglGetPlatformDisplayEXT");
    if (!get_display)
        die("eglGetPlatformDisplayEXT is missing (Mesa's EGL: Debian package libegl-mesa0)");
    EGLDisplay dpy = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, NULL);
    EGLint major, minor;
    if (dpy == EGL_NO_DISPLAY || !eglInitialize(dpy, &major, &minor))
        die("no EGL surfaceless display (0x%x); Debian packages: libegl-mesa0 libgl1-mesa-dri", eglGetError());
    if (!eglBindAPI(EGL_OPENGL_API))
        die("eglBindAPI(EGL_OPENGL_API) failed (0x%x)", eglGetError());
    const EGLint cfg_attrs[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT,
                                EGL_NONE};
    EGLConfig cfg;
    EGLint ncfg = 0;
    if (!eglChooseConfig(dpy, cfg_attrs, &cfg, 1, &ncfg) || ncfg < 1)
        die("no EGL config for desktop OpenGL (0x%x)", eglGetError());
    const EGLint ctx_attrs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                                EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                EGL_NONE};
    EGLContext ctx = eglCreateContext(dpy, cfg, EGL_NO_CONTEXT, ctx_attrs);
    if (ctx == EGL_NO_CONTEXT)
        die("no OpenGL 3.3 core context (0x%x)", eglGetError());
    if (!eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx))
        die("eglMakeCurrent without a surface failed (0x%x)", eglGetError());
    return dpy;
}

static double now_ms(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    Opts o = parse(argc, argv);
    Mesh m = load_obj(o.obj);

    /* Software rendering on llvmpipe even where a GPU driver exists; an
     * explicit choice in the environment wins. */
    setenv("LIBGL_ALWAYS_SOFTWARE", "1", 0);
    setenv("GALLIUM_DRIVER", "llvmpipe", 0);
    EGLDisplay dpy = egl_init();
    const char *renderer = (const char *)glGetString(GL_RENDERER);
    const char *lpt = getenv("LP_NUM_THREADS");
    if (!renderer)
        die("glGetString(GL_RENDERER) failed");
    fprintf(stderr, "glpeer: GL_RENDERER %s, GL_VERSION %s, LP_NUM_THREADS=%s\n", renderer,
            (const char *)glGetString(GL_VERSION), lpt ? lpt : "(unset)");
    if (!strstr(renderer, "llvmpipe")) {
        if (o.require_llvmpipe)
            die("GL_RENDERER is '%s', not llvmpipe", renderer);
        fprintf(stderr, "glpeer: warning: GL_RENDERER is not llvmpipe\n");
    }

    GLuint fbo, rb[2];
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glGenRenderbuffers(2, rb);
    glBindRenderbuffer(GL_RENDERBUFFER, rb[0]);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, o.width, o.height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb[0]);
    glBindRenderbuffer(GL_RENDERBUFFER, rb[1]);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, o.width, o.height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb[1]);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        die("framebuffer incomplete (%dx%d too large?)", o.width, o.height);

    const char *defs = o.gouraud ? "#define GOURAUD 1\n" : "";
    GLuint prog = glCreateProgram();
    glAttachShader(prog, shader(GL_VERTEX_SHADER, defs, VERT));
    glAttachShader(prog, shader(GL_FRAGMENT_SHADER, defs, FRAG));
    glLinkProgram(prog);
    GLint ok = 0;
    glGetProgramiv(prog, GL_LINK_STATUS, &ok);
    if (!ok)
        die("program link failed");
    glUseProgram(prog);

    double mvp[16];
    float fm[16];
    mvp_matrix(&o, mvp);
    for (int i = 0; i < 16; i++)
        fm[i] = (float)mvp[i];
    vec3 l = unit(o.light_dir);
#define U(name) glGetUniformLocation(prog, name)
    glUniformMatrix4fv(U("mvp"), 1, GL_FALSE, fm);
    glUniform3f(U("eye"), (float)o.eye.x, (float)o.eye.y, (float)o.eye.z);
    glUniform3f(U("light_dir"), (float)l.x, (float)l.y, (float)l.z);
    glUniform3f(U("light_color"), (float)o.light_color.x, (float)o.light_color.y, (float)o.light_color.z);
    glUniform3f(U("albedo"), (float)o.albedo.x, (float)o.albedo.y, (float)o.albedo.z);
    glUniform1f(U("ambient"), (float)o.ambient);
    glUniform1f(U("kd"), (float)o.kd);
    glUniform1f(U("ks"), (float)o.ks);
    glUniform1f(U("shininess"), (float)o.shininess);
#undef U

    GLuint vao, buf[2];
    glGenVertexArrays(1, &vao);
    glBindVertexArray(vao);
    glGenBuffers(2, buf);
    glBindBuffer(GL_ARRAY_BUFFER, buf[0]);
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)m.nverts * 6 * (GLsizeiptr)sizeof(float), m.verts, GL_STATIC_DRAW);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), (void *)0);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), (void *)(3 * sizeof(float)));
    glEnableVertexAttribArray(0);
    glEnableVertexAttribArray(1);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, buf[1]);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, (GLsizeiptr)m.ntri * 3 * (GLsizeiptr)sizeof(uint32_t), m.idx,
                 GL_STATIC_DRAW);

    glViewport(0, 0, o.width, o.height);
    glDisable(GL_DITHER);
    glDisable(GL_BLEND);
    glDisable(GL_CULL_FACE);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glClearColor(0, 0, 0, 1);
    glClearDepth(1.0);
    if (glGetError() != GL_NO_ERROR)
        die("GL setup failed");

    /* The first frames JIT-compile llvmpipe's shader variants: --warmup. */
    double *ms = xalloc(NULL, (size_t)o.frames * sizeof(double));
    for (int i = -o.warmup; i < o.frames; i++) {
        double t0 = now_ms();
        glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
        glDrawElements(GL_TRIANGLES, m.ntri * 3, GL_UNSIGNED_INT, (void *)0);
        glFinish();
        if (i >= 0)
            ms[i] = now_ms() - t0;
    }
    if (glGetError() != GL_NO_ERROR)
        die("drawing failed");

    if (o.out) {
        size_t w = (size_t)o.width, h = (size_t)o.height;
        unsigned char *px = xalloc(NULL, w * h * 4), *rgb = xalloc(NULL, w * h * 3);
        glPixelStorei(GL_PACK_ALIGNMENT, 1);
        glReadPixels(0, 0, o.width, o.height, GL_RGBA, GL_UNSIGNED_BYTE, px);
        for (size_t y = 0; y < h; y++) /* GL's row 0 is the bottom */
            for (size_t x = 0; x < w; x++)
                memcpy(rgb + (y * w + x) * 3, px + ((h - 1 - y) * w + x) * 4, 3);
        FILE *f = fopen(o.out, "wb");
        if (!f)
            die("cannot write '%s': %s", o.out, strerror(errno));
        fprintf(f, "P6\n%zu %zu\n255\n", w, h);
        fwrite(rgb, 1, w * h * 3, f);
        if (fclose(f) != 0)
            die("error writing '%s'", o.out);
        free(px), free(rgb);
    }

    double min = ms[0];
    for (int i = 1; i < o.frames; i++)
        min = ms[i] < min ? ms[i] : min;
    qsort(ms, (size_t)o.frames, sizeof(double), cmp_double);
    int k = o.frames / 2;
    double med = o.frames % 2 ? ms[k] : 0.5 * (ms[k - 1] + ms[k]);
    printf("{\"renderer\":\"");
    for (const char *c = renderer; *c; c++)
        if (*c != '"' && *c != '\\' && (unsigned char)*c >= 0x20)
            putchar(*c);
    printf("\",\"width\":%d,\"height\":%d,\"triangles\":%d,\"mode\":\"%s\",\"draw_ms_median\":%.4f,"
           "\"draw_ms_min\":%.4f,\"frames\":%d,\"warmup\":%d,\"gpu_vertices\":%d,\"lp_num_threads\":",
           o.width, o.height, m.ntri, o.gouraud ? "gouraud" : "phong", med, min, o.frames, o.warmup, m.nverts);
    if (lpt && strspn(lpt, "0123456789") == strlen(lpt) && *lpt)
        printf("%s}\n", lpt);
    else
        printf("null}\n");

    eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglTerminate(dpy);
    free(ms), free(m.verts), free(m.idx);
    return 0;
}
