/* demq.c - the client: a git-style subcommand table over demqd's HTTP/JSON API (schema/api.md),
 * spoken with libcurl on the daemon's Unix socket, JSON with jansson. It never opens the queue
 * database and never parses trajectories: what it shows comes from the API, plus the job
 * directory's small JSON files and attempt logs when the state directory is on this machine.
 * Exit status: 0 ok, 1 a failure reported by the daemon, 2 usage, 69 daemon unreachable. */
#include <curl/curl.h>
#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define EXIT_DAEMON 1
#define EXIT_USAGE 2
#define EXIT_UNREACHABLE 69

/* the options every subcommand takes, and where the daemon is */
static const char *opt_socket, *opt_state_dir;
static int opt_json;
static char sock_path[PATH_MAX], state_dir[PATH_MAX];
static CURL *curl;

static void sleep_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static void resolve_socket(void)
{
    const char *s = opt_socket ? opt_socket : getenv("DEMQ_SOCKET");
    const char *d = opt_state_dir ? opt_state_dir : getenv("DEMQ_STATE");
    if (!d || !*d)
        d = "./demq-state";
    snprintf(state_dir, sizeof state_dir, "%s", d);
    if (s && *s)
        snprintf(sock_path, sizeof sock_path, "%s", s);
    else
        snprintf(sock_path, sizeof sock_path, "%s/demqd.sock", d);
}

/* ------------------------------------------------------------------------------------------ */
/* HTTP */

struct buf {
    char *p;
    size_t n;
};

static size_t on_data(char *p, size_t size, size_t n, void *arg)
{
    struct buf *b = arg;
    char *q = realloc(b->p, b->n + size * n + 1);
    if (!q)
        return 0;
    memcpy(q + b->n, p, size * n);
    b->n += size * n;
    q[b->n] = 0;
    b->p = q;
    return size * n;
}

/* api: METHOD PATH with BODY (may be NULL; stolen). On 2xx stores the reply in *out and returns
 * 0. Otherwise prints one line (unless quiet) and returns 1 (the daemon's error; *http_status
 * says which) or 69 (no daemon answered). */
static int api_ex(const char *method, const char *path, json_t *body, json_t **out,
                  long *http_status, int is_quiet)
{
    *out = NULL;
    if (!curl && !(curl = curl_easy_init())) {
        fprintf(stderr, "demq: cannot initialise libcurl\n");
        json_decref(body);
        return EXIT_UNREACHABLE;
    }
    char url[9000];
    snprintf(url, sizeof url, "http://demqd%s", path);
    char *text = body ? json_dumps(body, JSON_COMPACT) : NULL;
    json_decref(body);
    struct buf b = {0};
    struct curl_slist *hdr = curl_slist_append(NULL, "Content-Type: application/json");
    curl_easy_reset(curl);
    curl_easy_setopt(curl, CURLOPT_UNIX_SOCKET_PATH, sock_path);
    curl_easy_setopt(curl, CURLOPT_URL, url);
    curl_easy_setopt(curl, CURLOPT_CUSTOMREQUEST, method);
    curl_easy_setopt(curl, CURLOPT_HTTPHEADER, hdr);
    curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, on_data);
    curl_easy_setopt(curl, CURLOPT_WRITEDATA, &b);
    curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT_MS, 5000L);
    curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, 60000L);
    if (!strcmp(method, "POST"))
        curl_easy_setopt(curl, CURLOPT_POSTFIELDS, text ? text : "{}");
    CURLcode rc = curl_easy_perform(curl);
    curl_slist_free_all(hdr);
    free(text);
    long status = 0;
    int ret = 0;
    if (rc != CURLE_OK) {
        if (!is_quiet) {
            if (rc == CURLE_COULDNT_CONNECT)
                fprintf(stderr, "demq: no daemon at '%s'; start one with 'demq daemon start'\n",
                        sock_path);
            else
                fprintf(stderr, "demq: cannot talk to the daemon at '%s': %s\n", sock_path,
                        curl_easy_strerror(rc));
        }
        ret = EXIT_UNREACHABLE;
        goto done;
    }
    curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &status);
    json_error_t err;
    json_t *j = b.p ? json_loads(b.p, 0, &err) : NULL;
    if (status >= 200 && status < 300 && json_is_object(j)) {
        *out = j;
    } else {
        if (!is_quiet) {
            const char *msg = json_string_value(json_object_get(j, "error"));
            if (msg)
                fprintf(stderr, "demq: %s\n", msg);
            else
                fprintf(stderr, "demq: the daemon answered %ld with no JSON reply\n", status);
        }
        json_decref(j);
        ret = EXIT_DAEMON;
    }
done:
    if (http_status)
        *http_status = status;
    free(b.p);
    return ret;
}

static int api(const char *method, const char *path, json_t *body, json_t **out)
{
    return api_ex(method, path, body, out, NULL, 0);
}

/* ------------------------------------------------------------------------------------------ */
/* command lines */

enum opt_kind { OPT_FLAG, OPT_STR };
struct opt {
    const char *name;
    enum opt_kind kind;
    const char **val; /* OPT_STR */
    int *flag;        /* OPT_FLAG */
};

struct cmd {
    const char *name;
    int (*fn)(int argc, char **argv);
    const char *summary;
    const char *help;
};
static const struct cmd *cur_cmd;

static int usage_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "demq%s%s: ", cur_cmd ? " " : "", cur_cmd ? cur_cmd->name : "");
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "; see 'demq %s--help'\n", cur_cmd ? cur_cmd->name : "");
    va_end(ap);
    return EXIT_USAGE;
}

/* parse_opts: the options of OPTS plus --socket, --state-dir, --json, --help, anywhere on the
 * line; positional arguments are left in pos[0..*n_pos). Returns 0, -1 (help printed) or 2. */
static int parse_opts(int argc, char **argv, const struct opt *opts, char **pos, int *n_pos)
{
    static int help;
    const struct opt common[] = {{"socket", OPT_STR, &opt_socket, NULL},
                                 {"state-dir", OPT_STR, &opt_state_dir, NULL},
                                 {"json", OPT_FLAG, NULL, &opt_json},
                                 {"help", OPT_FLAG, NULL, &help},
                                 {NULL, 0, NULL, NULL}};
    *n_pos = 0;
    int is_positional_only = 0;
    for (int i = 1; i < argc; i++) {
        char *a = argv[i];
        if (is_positional_only || strncmp(a, "--", 2) || !a[2]) {
            if (!strcmp(a, "--") && !is_positional_only) {
                is_positional_only = 1;
                continue;
            }
            pos[(*n_pos)++] = a;
            continue;
        }
        char name[64];
        const char *eq = strchr(a + 2, '=');
        snprintf(name, sizeof name, "%.*s", eq ? (int)(eq - a - 2) : 63, a + 2);
        const struct opt *o = NULL;
        for (const struct opt *t = opts; t && t->name && !o; t++)
            if (!strcmp(t->name, name))
                o = t;
        for (const struct opt *t = common; t->name && !o; t++)
            if (!strcmp(t->name, name))
                o = t;
        if (!o)
            return usage_error("unknown option '--%s'", name);
        if (o->kind == OPT_FLAG) {
            if (eq)
                return usage_error("option '--%s' takes no value", name);
            *o->flag = 1;
        } else if (eq) {
            *o->val = eq + 1;
        } else if (i + 1 < argc) {
            *o->val = argv[++i];
        } else {
            return usage_error("option '--%s' needs a value", name);
        }
    }
    if (help) {
        printf("%s", cur_cmd->help);
        return -1;
    }
    resolve_socket();
    return 0;
}

#define PARSE(opts, max_pos)                                                                       \
    char *pos[256];                                                                                \
    int n_pos = 0;                                                                                 \
    if (argc > 256)                                                                                \
        return usage_error("too many arguments");                                                  \
    {                                                                                              \
        int prc_ = parse_opts(argc, argv, opts, pos, &n_pos);                                      \
        if (prc_)                                                                                  \
            return prc_ < 0 ? 0 : prc_;                                                            \
    }                                                                                              \
    if (n_pos > (max_pos))                                                                         \
        return usage_error("unexpected argument '%s'", pos[max_pos]);

static int parse_real(const char *name, const char *s, double *x)
{
    char *end;
    errno = 0;
    *x = strtod(s, &end);
    if (!*s || *end || errno || !isfinite(*x))
        return usage_error("--%s: '%s' is not a number", name, s);
    return 0;
}

static int parse_int(const char *name, const char *s, long long *x)
{
    char *end;
    errno = 0;
    *x = strtoll(s, &end, 10);
    if (!*s || *end || errno)
        return usage_error("--%s: '%s' is not an integer", name, s);
    return 0;
}

/* the job options shared by submit and sweep (all optional there: the daemon checks ranges) */
static const char *o_mu, *o_gamma, *o_seed, *o_n, *o_cycles, *o_strain, *o_pressure, *o_inertial,
    *o_priority, *o_packing, *o_hires, *o_sweep, *o_name, *o_seeds, *o_state, *o_attempt,
    *o_workers, *o_format, *o_interval, *o_output, *o_transient;
static int o_follow, o_no_plot;

#define JOB_OPTS                                                                                   \
    {"n", OPT_STR, &o_n, NULL}, {"cycles", OPT_STR, &o_cycles, NULL},                              \
        {"strain", OPT_STR, &o_strain, NULL}, {"pressure", OPT_STR, &o_pressure, NULL},            \
        {"inertial-number", OPT_STR, &o_inertial, NULL}, {"priority", OPT_STR, &o_priority, NULL}, \
        {"packing", OPT_STR, &o_packing, NULL},                                                    \
    {                                                                                              \
        "hires-cycles", OPT_STR, &o_hires, NULL                                                    \
    }

static int add_job_opts(json_t *req)
{
    struct {
        const char *name, *field, *val;
        int is_int;
    } f[] = {{"n", "n", o_n, 1},
             {"cycles", "cycles", o_cycles, 1},
             {"strain", "strain", o_strain, 0},
             {"pressure", "pressure", o_pressure, 0},
             {"inertial-number", "inertial_number", o_inertial, 0},
             {"priority", "priority", o_priority, 1}};
    for (size_t i = 0; i < sizeof f / sizeof f[0]; i++) {
        if (!f[i].val)
            continue;
        if (f[i].is_int) {
            long long v;
            if (parse_int(f[i].name, f[i].val, &v))
                return EXIT_USAGE;
            json_object_set_new(req, f[i].field, json_integer(v));
        } else {
            double v;
            if (parse_real(f[i].name, f[i].val, &v))
                return EXIT_USAGE;
            json_object_set_new(req, f[i].field, json_real(v));
        }
    }
    if (o_packing) {
        /* the daemon wants an absolute path; the file itself is the engine's to check */
        char abs[PATH_MAX], cwd[PATH_MAX];
        if (o_packing[0] == '/' || !getcwd(cwd, sizeof cwd))
            snprintf(abs, sizeof abs, "%s", o_packing);
        else
            snprintf(abs, sizeof abs, "%.2000s/%.2000s", cwd, o_packing);
        json_object_set_new(req, "packing", json_string(abs));
    }
    if (o_hires)
        json_object_set_new(req, "hires_cycles", json_string(o_hires));
    return 0;
}

static void print_json(json_t *j)
{
    char *s = json_dumps(j, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
    if (s)
        printf("%s\n", s);
    free(s);
}

static double num(json_t *o, const char *k)
{
    json_t *v = json_object_get(o, k);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

static const char *str(json_t *o, const char *k)
{
    const char *s = json_string_value(json_object_get(o, k));
    return s ? s : "";
}

/* the shortest %g that reads back to the same double (0.1, not 0.10000000000000001) */
static void fprint_real(FILE *f, double x)
{
    char b[64];
    for (int prec = 15; prec <= 17; prec++) {
        snprintf(b, sizeof b, "%.*g", prec, x);
        if (strtod(b, NULL) == x)
            break;
    }
    fprintf(f, "%s", b);
}

static void print_real(double x)
{
    fprint_real(stdout, x);
}

/* ------------------------------------------------------------------------------------------ */
/* finding jobs: an id (the number ls prints) or a key (16 hex digits) */

static int get_job(const char *id, json_t **job_reply)
{
    char path[256], key[32] = "";
    char *end;
    long long n = strtoll(id, &end, 10);
    if (strlen(id) == 16 && strspn(id, "0123456789abcdef") == 16) {
        snprintf(key, sizeof key, "%s", id);
    } else if (*id && !*end && n > 0) {
        json_t *r;
        snprintf(path, sizeof path, "/v1/jobs?limit=1&after=%lld", n - 1);
        int rc = api("GET", path, NULL, &r);
        if (rc)
            return rc;
        json_t *j = json_array_get(json_object_get(r, "jobs"), 0);
        if (j && json_integer_value(json_object_get(j, "id")) == n)
            snprintf(key, sizeof key, "%s", str(j, "key"));
        json_decref(r);
        if (!*key) {
            fprintf(stderr, "demq: no job %lld; list them with 'demq ls'\n", n);
            return EXIT_DAEMON;
        }
    } else {
        return usage_error("'%s' is not a job id (a number) or key (16 hex digits)", id);
    }
    snprintf(path, sizeof path, "/v1/jobs/%s", key);
    return api("GET", path, NULL, job_reply);
}

static void url_add(char *q, size_t cap, const char *k, const char *v)
{
    if (!v)
        return;
    size_t n = strlen(q);
    char *e = curl_easy_escape(curl, v, 0);
    snprintf(q + n, cap - n, "%s%s=%s", n ? "&" : "", k, e ? e : "");
    curl_free(e);
}

/* list_jobs: every job matching the filters, all pages, in submission order */
static int list_jobs(const char *state, const char *sweep, const char *mu, const char *gamma,
                     json_t **jobs)
{
    if (!curl)
        curl = curl_easy_init();
    *jobs = json_array();
    long long after = 0;
    for (;;) {
        char q[4096] = "", path[4200];
        url_add(q, sizeof q, "state", state);
        url_add(q, sizeof q, "sweep", sweep);
        url_add(q, sizeof q, "mu", mu);
        url_add(q, sizeof q, "gamma", gamma);
        snprintf(path, sizeof path, "/v1/jobs?%s%slimit=1000&after=%lld", q, *q ? "&" : "", after);
        json_t *r;
        int rc = api("GET", path, NULL, &r);
        if (rc) {
            json_decref(*jobs);
            *jobs = NULL;
            return rc;
        }
        json_array_extend(*jobs, json_object_get(r, "jobs"));
        json_t *next = json_object_get(r, "next");
        int has_more = json_is_integer(next);
        after = json_integer_value(next);
        json_decref(r);
        if (!has_more)
            return 0;
    }
}

static int is_done_state(const char *s)
{
    return !strcmp(s, "succeeded") || !strcmp(s, "failed") || !strcmp(s, "cancelled");
}

static void fmt_eta(char *out, size_t cap, double s)
{
    if (!(s >= 0))
        snprintf(out, cap, "-");
    else if (s < 100)
        snprintf(out, cap, "%.0fs", s);
    else if (s < 6000)
        snprintf(out, cap, "%.0fm", s / 60);
    else if (s < 360000)
        snprintf(out, cap, "%.1fh", s / 3600);
    else
        snprintf(out, cap, "%.0fd", s / 86400);
}

/* cycles done and total of a job (total from the progress, else the job's cycles) */
static void job_cycles(json_t *j, long long *done, long long *total)
{
    json_t *p = json_object_get(j, "progress");
    *done = json_integer_value(json_object_get(p, "cycle"));
    *total = json_integer_value(json_object_get(p, "cycles"));
    if (!*total)
        *total = json_integer_value(json_object_get(j, "cycles"));
    if (!strcmp(str(j, "state"), "succeeded") && *total)
        *done = *total;
}

/* the state to show: a running job still jamming its packing says so */
static const char *shown_state(json_t *j)
{
    const char *p = str(json_object_get(j, "progress"), "state");
    if (!strcmp(str(j, "state"), "running") && !strcmp(p, "starting"))
        return "starting";
    return str(j, "state");
}

static void print_row(json_t *j)
{
    json_t *p = json_object_get(j, "progress");
    long long done, total;
    job_cycles(j, &done, &total);
    char cyc[64], eta[32], phi[32], rate[32];
    if (total)
        snprintf(cyc, sizeof cyc, "%lld/%lld", done, total);
    else
        snprintf(cyc, sizeof cyc, "%lld/-", done);
    double ph = num(p, "phi"), r = num(p, "steps_per_s");
    snprintf(phi, sizeof phi, isnan(ph) ? "-" : "%.4f", ph);
    snprintf(rate, sizeof rate, isnan(r) || !strcmp(str(j, "state"), "succeeded") ? "-" : "%.0f/s",
             r);
    fmt_eta(eta, sizeof eta, strcmp(str(j, "state"), "running") ? -1 : num(p, "eta_s"));
    printf("%5lld  %-16s  %-8.4g %-8.4g %5lld  %-10s %11s  %-7s %9s %6s\n",
           (long long)json_integer_value(json_object_get(j, "id")), str(j, "key"), num(j, "mu"),
           num(j, "gamma"), (long long)json_integer_value(json_object_get(j, "seed")),
           shown_state(j), cyc, phi, rate, eta);
}

static void print_header(void)
{
    printf("%5s  %-16s  %-8s %-8s %5s  %-10s %11s  %-7s %9s %6s\n", "id", "key", "mu", "Gamma",
           "seed", "state", "cycle/total", "phi", "rate", "ETA");
}

/* ------------------------------------------------------------------------------------------ */
/* the subcommands */

static int cmd_submit(int argc, char **argv)
{
    const struct opt opts[] = {{"mu", OPT_STR, &o_mu, NULL},
                               {"gamma", OPT_STR, &o_gamma, NULL},
                               {"seed", OPT_STR, &o_seed, NULL},
                               {"sweep", OPT_STR, &o_sweep, NULL},
                               JOB_OPTS,
                               {NULL, 0, NULL, NULL}};
    PARSE(opts, 0);
    if (!o_mu || !o_gamma || !o_seed)
        return usage_error("--mu, --gamma and --seed are required");
    double mu, gamma;
    long long seed;
    if (parse_real("mu", o_mu, &mu) || parse_real("gamma", o_gamma, &gamma) ||
        parse_int("seed", o_seed, &seed))
        return EXIT_USAGE;
    json_t *req = json_pack("{s:f, s:f, s:I}", "mu", mu, "gamma", gamma, "seed", seed);
    if (o_sweep)
        json_object_set_new(req, "sweep", json_string(o_sweep));
    if (add_job_opts(req)) {
        json_decref(req);
        return EXIT_USAGE;
    }
    json_t *r;
    int rc = api("POST", "/v1/jobs", req, &r);
    if (rc)
        return rc;
    if (opt_json) {
        print_json(r);
    } else {
        json_t *j = json_object_get(r, "job");
        printf("%s job %lld (key %s): mu %g, Gamma %g, seed %lld, %s\n",
               json_is_true(json_object_get(r, "created")) ? "submitted" : "already exists:",
               (long long)json_integer_value(json_object_get(j, "id")), str(j, "key"), num(j, "mu"),
               num(j, "gamma"), (long long)json_integer_value(json_object_get(j, "seed")),
               str(j, "state"));
    }
    json_decref(r);
    return 0;
}

/* parse_list: "0,0.1,1" (reals) or, with is_int, "1-5,7" (integers and ranges) */
static int parse_list(const char *name, const char *s, int is_int, json_t **out)
{
    *out = json_array();
    char *copy = strdup(s), *save = NULL;
    int rc = 0;
    for (char *t = strtok_r(copy, ",", &save); t && !rc; t = strtok_r(NULL, ",", &save)) {
        if (is_int) {
            char *dash = strchr(t + 1, '-');
            long long a, b;
            if (dash) {
                *dash = 0;
                rc = parse_int(name, t, &a) || parse_int(name, dash + 1, &b);
                if (!rc && (b < a || b - a >= 100000))
                    rc = usage_error("--%s: '%s-%s' is not a range a-b with a <= b", name, t,
                                     dash + 1);
            } else {
                rc = parse_int(name, t, &a);
                b = a;
            }
            for (long long x = a; !rc && x <= b; x++)
                json_array_append_new(*out, json_integer(x));
        } else {
            double x;
            rc = parse_real(name, t, &x);
            if (!rc)
                json_array_append_new(*out, json_real(x));
        }
    }
    free(copy);
    if (!rc && !json_array_size(*out))
        rc = usage_error("--%s: an empty list", name);
    if (rc) {
        json_decref(*out);
        *out = NULL;
        return EXIT_USAGE;
    }
    return 0;
}

static int cmd_sweep(int argc, char **argv)
{
    const struct opt opts[] = {{"name", OPT_STR, &o_name, NULL},
                               {"mu", OPT_STR, &o_mu, NULL},
                               {"gamma", OPT_STR, &o_gamma, NULL},
                               {"seeds", OPT_STR, &o_seeds, NULL},
                               JOB_OPTS,
                               {NULL, 0, NULL, NULL}};
    PARSE(opts, 0);
    if (!o_name || !o_mu || !o_gamma || !o_seeds)
        return usage_error("--name, --mu, --gamma and --seeds are required");
    json_t *mu, *gamma, *seeds;
    if (parse_list("mu", o_mu, 0, &mu))
        return EXIT_USAGE;
    if (parse_list("gamma", o_gamma, 0, &gamma)) {
        json_decref(mu);
        return EXIT_USAGE;
    }
    if (parse_list("seeds", o_seeds, 1, &seeds)) {
        json_decref(mu);
        json_decref(gamma);
        return EXIT_USAGE;
    }
    json_t *req =
        json_pack("{s:s, s:o, s:o, s:o}", "name", o_name, "mu", mu, "gamma", gamma, "seeds", seeds);
    if (add_job_opts(req)) {
        json_decref(req);
        return EXIT_USAGE;
    }
    json_t *r;
    int rc = api("POST", "/v1/sweeps", req, &r);
    if (rc)
        return rc;
    if (opt_json) {
        print_json(r);
    } else {
        long long n = json_integer_value(json_object_get(r, "jobs"));
        long long c = json_integer_value(json_object_get(r, "created"));
        printf("sweep %s: %lld jobs, %lld new, %lld already existed\n", str(r, "sweep"), n, c,
               n - c);
    }
    json_decref(r);
    return 0;
}

static int cmd_ls(int argc, char **argv)
{
    const struct opt opts[] = {{"state", OPT_STR, &o_state, NULL},
                               {"sweep", OPT_STR, &o_sweep, NULL},
                               {"mu", OPT_STR, &o_mu, NULL},
                               {"gamma", OPT_STR, &o_gamma, NULL},
                               {NULL, 0, NULL, NULL}};
    PARSE(opts, 0);
    double x;
    if ((o_mu && parse_real("mu", o_mu, &x)) || (o_gamma && parse_real("gamma", o_gamma, &x)))
        return EXIT_USAGE;
    json_t *jobs;
    int rc = list_jobs(o_state, o_sweep, o_mu, o_gamma, &jobs);
    if (rc)
        return rc;
    if (opt_json) {
        json_t *o = json_pack("{s:o}", "jobs", jobs);
        print_json(o);
        json_decref(o);
        return 0;
    }
    print_header();
    size_t i;
    json_t *j;
    json_array_foreach(jobs, i, j) print_row(j);
    if (!json_array_size(jobs))
        printf("(no jobs)\n");
    json_decref(jobs);
    return 0;
}

/* the daemon's state directory (from /v1/status: the daemon may run in another directory) */
static int daemon_state_dir(char *out, size_t cap)
{
    json_t *s;
    int rc = api("GET", "/v1/status", NULL, &s);
    if (rc)
        return rc;
    snprintf(out, cap, "%s", str(s, "state_dir"));
    json_decref(s);
    return 0;
}

static int cmd_show(int argc, char **argv)
{
    PARSE(NULL, 1);
    if (n_pos != 1)
        return usage_error("which job? give one id or key");
    json_t *r;
    int rc = get_job(pos[0], &r);
    if (rc)
        return rc;
    char dir[PATH_MAX];
    json_t *j = json_object_get(r, "job");
    if ((rc = daemon_state_dir(dir, sizeof dir))) {
        json_decref(r);
        return rc;
    }
    char jdir[PATH_MAX + 64];
    snprintf(jdir, sizeof jdir, "%.3000s/jobs/%s", dir, str(j, "key"));
    json_object_set_new(j, "dir", json_string(jdir));
    if (opt_json) {
        print_json(r);
        json_decref(r);
        return 0;
    }
    printf("job %lld  key %s  state %s\n", (long long)json_integer_value(json_object_get(j, "id")),
           str(j, "key"), str(j, "state"));
    printf("  mu ");
    print_real(num(j, "mu"));
    printf("  Gamma ");
    print_real(num(j, "gamma"));
    printf("  seed %lld  N %lld\n", (long long)json_integer_value(json_object_get(j, "seed")),
           (long long)json_integer_value(json_object_get(j, "n")));
    printf("  pressure %g  I %g  cycles %s  strain %s  packing %s\n", num(j, "pressure"),
           num(j, "inertial_number"),
           json_is_integer(json_object_get(j, "cycles")) ? "set" : "from strain",
           json_is_number(json_object_get(j, "strain")) ? "set" : "-",
           json_is_string(json_object_get(j, "packing")) ? str(j, "packing") : "(jammed)");
    long long done, total;
    job_cycles(j, &done, &total);
    printf("  priority %lld  attempts %lld  failures %lld  engine %s\n",
           (long long)json_integer_value(json_object_get(j, "priority")),
           (long long)json_integer_value(json_object_get(j, "attempts")),
           (long long)json_integer_value(json_object_get(j, "failures")), str(j, "engine_version"));
    if (json_is_string(json_object_get(j, "last_error")))
        printf("  last error: %s\n", str(j, "last_error"));
    json_t *sw = json_object_get(j, "sweeps");
    if (json_array_size(sw)) {
        printf("  sweeps:");
        size_t i;
        json_t *s;
        json_array_foreach(sw, i, s) printf(" %s", json_string_value(s));
        printf("\n");
    }
    json_t *p = json_object_get(j, "progress");
    if (json_is_object(p)) {
        char eta[32];
        fmt_eta(eta, sizeof eta, num(p, "eta_s"));
        printf("  progress: %s, cycle %lld/%lld, phi %.5f, pressure %.5g, %.0f steps/s, ETA %s\n",
               str(p, "state"), done, total, num(p, "phi"), num(p, "pressure"),
               num(p, "steps_per_s"), eta);
    }
    size_t i;
    json_t *a;
    json_array_foreach(json_object_get(j, "attempts_list"), i, a)
    {
        json_t *es = json_object_get(a, "exit_status"), *sg = json_object_get(a, "term_signal");
        char how[64] = "";
        if (json_is_integer(es))
            snprintf(how, sizeof how, ", exit %lld", (long long)json_integer_value(es));
        else if (json_is_integer(sg))
            snprintf(how, sizeof how, ", signal %lld", (long long)json_integer_value(sg));
        printf("  attempt %lld: %s (pid %lld on %s%s)  log %s/attempts/%lld.log\n",
               (long long)json_integer_value(json_object_get(a, "n")),
               json_is_string(json_object_get(a, "outcome")) ? str(a, "outcome") : "running",
               (long long)json_integer_value(json_object_get(a, "pid")), str(a, "host"), how, jdir,
               (long long)json_integer_value(json_object_get(a, "n")));
    }
    printf("  directory %s\n", jdir);
    json_decref(r);
    return 0;
}

/* cancel, hold, release, retry, priority: on the ids given, or every job of --sweep (there, a
 * job whose state does not allow the action is skipped and counted) */
static int do_action(const char *action, int argc, char **argv)
{
    const struct opt opts[] = {{"sweep", OPT_STR, &o_sweep, NULL}, {NULL, 0, NULL, NULL}};
    PARSE(opts, 255);
    int first = 0;
    long long prio = 0;
    if (!strcmp(action, "priority")) {
        if (n_pos < 1)
            return usage_error("give the priority, then the jobs");
        if (parse_int("priority", pos[0], &prio))
            return EXIT_USAGE;
        first = 1;
    }
    if (n_pos == first && !o_sweep)
        return usage_error("which jobs? give ids or keys, or --sweep NAME");
    if (n_pos > first && o_sweep)
        return usage_error("give ids or --sweep, not both");
    json_t *keys = json_array();
    int ret = 0;
    if (o_sweep) {
        json_t *jobs;
        int rc = list_jobs(NULL, o_sweep, NULL, NULL, &jobs);
        if (rc) {
            json_decref(keys);
            return rc;
        }
        size_t i;
        json_t *j;
        json_array_foreach(jobs, i, j) json_array_append_new(keys, json_string(str(j, "key")));
        json_decref(jobs);
        if (!json_array_size(keys)) {
            fprintf(stderr, "demq: sweep '%s' has no jobs; list sweeps with 'demq ls'\n", o_sweep);
            json_decref(keys);
            return EXIT_DAEMON;
        }
    } else {
        for (int i = first; i < n_pos; i++) {
            json_t *r;
            int rc = get_job(pos[i], &r);
            if (rc == EXIT_UNREACHABLE || rc == EXIT_USAGE) {
                json_decref(keys);
                return rc;
            }
            if (rc)
                ret = rc;
            else
                json_array_append_new(keys, json_string(str(json_object_get(r, "job"), "key")));
            json_decref(r);
        }
    }
    json_t *done = json_array();
    size_t i;
    json_t *k;
    int n_skipped = 0;
    json_array_foreach(keys, i, k)
    {
        char path[256];
        snprintf(path, sizeof path, "/v1/jobs/%s/%s", json_string_value(k), action);
        json_t *body = !strcmp(action, "priority") ? json_pack("{s:I}", "priority", prio) : NULL;
        json_t *r;
        long status;
        int rc = api_ex("POST", path, body, &r, &status, o_sweep && 1);
        if (rc == EXIT_UNREACHABLE) {
            ret = rc;
            break;
        }
        if (rc && o_sweep && status == 409) {
            n_skipped++;
            continue;
        }
        if (rc) {
            if (o_sweep)
                fprintf(stderr, "demq: %s of job '%s' failed (status %ld)\n", action,
                        json_string_value(k), status);
            ret = rc;
            continue;
        }
        json_t *j = json_object_get(r, "job");
        if (!opt_json)
            printf("job %lld (%s): %s\n", (long long)json_integer_value(json_object_get(j, "id")),
                   str(j, "key"), str(j, "state"));
        json_array_append(done, j);
        json_decref(r);
    }
    if (opt_json) {
        json_t *o =
            json_pack("{s:s, s:O, s:i}", "action", action, "jobs", done, "skipped", n_skipped);
        print_json(o);
        json_decref(o);
    } else if (o_sweep) {
        printf("%s: %zu jobs of sweep %s, %d skipped (their state does not allow it)\n", action,
               json_array_size(done), o_sweep, n_skipped);
    }
    json_decref(done);
    json_decref(keys);
    return ret;
}

static int cmd_cancel(int argc, char **argv)
{
    return do_action("cancel", argc, argv);
}
static int cmd_hold(int argc, char **argv)
{
    return do_action("hold", argc, argv);
}
static int cmd_release(int argc, char **argv)
{
    return do_action("release", argc, argv);
}
static int cmd_retry(int argc, char **argv)
{
    return do_action("retry", argc, argv);
}
static int cmd_priority(int argc, char **argv)
{
    return do_action("priority", argc, argv);
}

static int cmd_logs(int argc, char **argv)
{
    const struct opt opts[] = {{"attempt", OPT_STR, &o_attempt, NULL},
                               {"follow", OPT_FLAG, NULL, &o_follow},
                               {NULL, 0, NULL, NULL}};
    PARSE(opts, 1);
    if (n_pos != 1)
        return usage_error("which job? give one id or key");
    long long n = 0;
    if (o_attempt && (parse_int("attempt", o_attempt, &n) || n < 1))
        return usage_error("--attempt: give a number from 1");
    json_t *r;
    int rc = get_job(pos[0], &r);
    if (rc)
        return rc;
    char dir[PATH_MAX], key[32];
    json_t *j = json_object_get(r, "job");
    snprintf(key, sizeof key, "%s", str(j, "key"));
    long long n_attempts = json_integer_value(json_object_get(j, "attempts"));
    json_decref(r);
    if (!n)
        n = n_attempts;
    if (n < 1) {
        fprintf(stderr, "demq: job %s has not started yet: no log\n", key);
        return EXIT_DAEMON;
    }
    if ((rc = daemon_state_dir(dir, sizeof dir)))
        return rc;
    char path[PATH_MAX + 128];
    snprintf(path, sizeof path, "%.3000s/jobs/%s/attempts/%lld.log", dir, key, n);
    FILE *f = fopen(path, "r");
    if (!f) {
        fprintf(stderr,
                "demq: cannot open '%s': %s (the log is read from the daemon's state "
                "directory, on its machine)\n",
                path, strerror(errno));
        return EXIT_DAEMON;
    }
    char line[8192];
    for (;;) {
        size_t m;
        while ((m = fread(line, 1, sizeof line, f)) > 0)
            fwrite(line, 1, m, stdout);
        fflush(stdout);
        if (!o_follow)
            break;
        /* follow until the attempt has ended: the job left running, or a newer attempt began */
        char jp[64];
        snprintf(jp, sizeof jp, "/v1/jobs/%s", key);
        if ((rc = api("GET", jp, NULL, &r)))
            break;
        j = json_object_get(r, "job");
        int is_live = !strcmp(str(j, "state"), "running") &&
                      json_integer_value(json_object_get(j, "attempts")) == n;
        json_decref(r);
        if (!is_live) {
            while ((m = fread(line, 1, sizeof line, f)) > 0)
                fwrite(line, 1, m, stdout);
            break;
        }
        clearerr(f);
        sleep_ms(500);
    }
    fclose(f);
    return rc;
}

/* ------------------------------------------------------------------------------------------ */
/* daemon start | stop | status */

static int find_demqd(char *out, size_t cap)
{
    const char *e = getenv("DEMQD");
    if (e && *e) {
        snprintf(out, cap, "%s", e);
        return access(out, X_OK);
    }
    char self[PATH_MAX];
    ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
    if (n <= 0)
        return -1;
    self[n] = 0;
    char *slash = strrchr(self, '/');
    *slash = 0;
    snprintf(out, cap, "%.3000s/demqd", self);
    if (!access(out, X_OK))
        return 0;
    snprintf(out, cap, "%.3000s/../daemon/demqd", self);
    return access(out, X_OK);
}

static int daemon_start(const char *workers)
{
    json_t *s;
    if (!api_ex("GET", "/v1/status", NULL, &s, NULL, 1)) {
        printf("a daemon already answers at '%s' (pid %lld)\n", sock_path,
               (long long)json_integer_value(json_object_get(s, "pid")));
        json_decref(s);
        return 0;
    }
    char bin[PATH_MAX];
    if (find_demqd(bin, sizeof bin)) {
        fprintf(stderr, "demq: cannot find demqd next to demq or in ../daemon/; set $DEMQD to "
                        "its path\n");
        return EXIT_UNREACHABLE;
    }
    if (mkdir(state_dir, 0700) && errno != EEXIST) {
        fprintf(stderr, "demq: cannot create '%s': %s\n", state_dir, strerror(errno));
        return EXIT_DAEMON;
    }
    char errpath[PATH_MAX + 32];
    snprintf(errpath, sizeof errpath, "%.3000s/demqd.stderr", state_dir);
    pid_t pid = fork();
    if (pid < 0) {
        fprintf(stderr, "demq: cannot fork: %s\n", strerror(errno));
        return EXIT_DAEMON;
    }
    if (pid == 0) {
        setsid();
        int in = open("/dev/null", O_RDONLY),
            err = open(errpath, O_WRONLY | O_CREAT | O_APPEND, 0600);
        if (in >= 0)
            dup2(in, 0);
        if (err >= 0) {
            dup2(err, 1);
            dup2(err, 2);
        }
        char *args[10];
        int k = 0;
        args[k++] = bin;
        args[k++] = "--state-dir";
        args[k++] = state_dir;
        if (opt_socket || getenv("DEMQ_SOCKET")) {
            args[k++] = "--socket";
            args[k++] = sock_path;
        }
        if (workers) {
            args[k++] = "--workers";
            args[k++] = (char *)workers;
        }
        args[k] = NULL;
        execv(bin, args);
        fprintf(stderr, "demq: cannot run '%s': %s\n", bin, strerror(errno));
        _exit(127);
    }
    for (int i = 0; i < 300; i++) { /* 30 s */
        int st;
        if (waitpid(pid, &st, WNOHANG) == pid) {
            char last[1024] = "";
            FILE *f = fopen(errpath, "r");
            while (f && fgets(last, sizeof last, f))
                ;
            if (f)
                fclose(f);
            last[strcspn(last, "\n")] = 0;
            fprintf(stderr, "demq: demqd exited with status %d: %s\n",
                    WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st), last);
            return EXIT_DAEMON;
        }
        if (!api_ex("GET", "/v1/status", NULL, &s, NULL, 1)) {
            if (opt_json)
                print_json(s);
            else
                printf("demqd started (pid %lld) on '%s', %lld workers\n",
                       (long long)json_integer_value(json_object_get(s, "pid")),
                       str(s, "state_dir"),
                       (long long)json_integer_value(json_object_get(s, "workers")));
            json_decref(s);
            return 0;
        }
        sleep_ms(100);
    }
    fprintf(stderr, "demq: demqd (pid %d) did not answer at '%s' within 30 s; see '%s'\n", (int)pid,
            sock_path, errpath);
    return EXIT_UNREACHABLE;
}

static int daemon_stop(void)
{
    json_t *s;
    int rc = api("GET", "/v1/status", NULL, &s);
    if (rc)
        return rc;
    pid_t pid = (pid_t)json_integer_value(json_object_get(s, "pid"));
    char host[256] = "";
    gethostname(host, sizeof host - 1);
    if (strcmp(host, str(s, "host"))) {
        fprintf(stderr, "demq: the daemon runs on host '%s', not here ('%s'); stop it there\n",
                str(s, "host"), host);
        json_decref(s);
        return EXIT_DAEMON;
    }
    json_decref(s);
    if (pid <= 0 || kill(pid, SIGTERM)) {
        fprintf(stderr, "demq: cannot signal demqd (pid %d): %s\n", (int)pid, strerror(errno));
        return EXIT_DAEMON;
    }
    /* workers checkpoint first (up to the daemon's --grace): wait while the process lives */
    for (int i = 0; i < 1200; i++) {
        if (kill(pid, 0) && errno == ESRCH) {
            printf("demqd (pid %d) stopped\n", (int)pid);
            return 0;
        }
        sleep_ms(100);
    }
    fprintf(stderr,
            "demq: demqd (pid %d) is still stopping after 120 s; its workers may be "
            "checkpointing, see its demqd.log\n",
            (int)pid);
    return EXIT_DAEMON;
}

static int daemon_status(void)
{
    json_t *s, *sum;
    int rc = api("GET", "/v1/status", NULL, &s);
    if (rc)
        return rc;
    if ((rc = api("GET", "/v1/summary", NULL, &sum))) {
        json_decref(s);
        return rc;
    }
    if (opt_json) {
        json_t *o = json_pack("{s:O, s:O}", "status", s, "summary", sum);
        print_json(o);
        json_decref(o);
    } else {
        json_t *st = json_object_get(sum, "states");
        printf("demqd %s, pid %lld on %s, up %.0f s%s\n", str(s, "version"),
               (long long)json_integer_value(json_object_get(s, "pid")), str(s, "host"),
               num(s, "uptime_s"),
               json_is_true(json_object_get(s, "is_stopping")) ? " (stopping)" : "");
        printf("  state dir %s\n  socket    %s\n  engine    %s (%s)\n", str(s, "state_dir"),
               str(s, "socket"), str(s, "engine"), str(s, "engine_version"));
        printf("  workers %lld, running %lld\n",
               (long long)json_integer_value(json_object_get(s, "workers")),
               (long long)json_integer_value(json_object_get(s, "running")));
        printf("  jobs: %lld total, %lld queued, %lld running, %lld succeeded, %lld failed, "
               "%lld cancelled, %lld held\n",
               (long long)json_integer_value(json_object_get(st, "total")),
               (long long)json_integer_value(json_object_get(st, "queued")),
               (long long)json_integer_value(json_object_get(st, "running")),
               (long long)json_integer_value(json_object_get(st, "succeeded")),
               (long long)json_integer_value(json_object_get(st, "failed")),
               (long long)json_integer_value(json_object_get(st, "cancelled")),
               (long long)json_integer_value(json_object_get(st, "held")));
    }
    json_decref(s);
    json_decref(sum);
    return 0;
}

static int cmd_daemon(int argc, char **argv)
{
    const struct opt opts[] = {{"workers", OPT_STR, &o_workers, NULL}, {NULL, 0, NULL, NULL}};
    PARSE(opts, 1);
    if (n_pos != 1)
        return usage_error("give 'start', 'stop' or 'status'");
    long long w;
    if (o_workers && (parse_int("workers", o_workers, &w) || w < 0))
        return usage_error("--workers: give a number from 0");
    if (o_workers && strcmp(pos[0], "start"))
        return usage_error("--workers is for 'daemon start'");
    if (!strcmp(pos[0], "start"))
        return daemon_start(o_workers);
    if (!strcmp(pos[0], "stop"))
        return daemon_stop();
    if (!strcmp(pos[0], "status"))
        return daemon_status();
    return usage_error("unknown action '%s' (start, stop or status)", pos[0]);
}

/* ------------------------------------------------------------------------------------------ */
/* watch */

static void bar(char *out, size_t width, double frac)
{
    size_t full = (size_t)(frac * (double)width + 0.5);
    if (full > width)
        full = width;
    for (size_t i = 0; i < width; i++)
        out[i] = i < full ? '#' : '.';
    out[width] = 0;
}

static int cmd_watch(int argc, char **argv)
{
    const struct opt opts[] = {{"sweep", OPT_STR, &o_sweep, NULL},
                               {"interval", OPT_STR, &o_interval, NULL},
                               {NULL, 0, NULL, NULL}};
    PARSE(opts, 0);
    double interval_s = 1;
    if (o_interval && (parse_real("interval", o_interval, &interval_s) || interval_s < 0.05))
        return usage_error("--interval: give seconds, at least 0.05");
    int is_tty = isatty(1);
    /* a drawing taller than the terminal cannot be redrawn in place: then only the jobs not
     * finished are drawn, as many as fit, and a count of the others */
    struct winsize ws = {0};
    int max_rows = is_tty && !ioctl(1, TIOCGWINSZ, &ws) && ws.ws_row > 4 ? ws.ws_row - 3 : 40;
    json_t *last = json_object(); /* key -> "state cycle" last printed (not a terminal) */
    int n_lines = 0, rc;
    for (;;) {
        json_t *jobs;
        if ((rc = list_jobs(NULL, o_sweep, NULL, NULL, &jobs)))
            break;
        if (!json_array_size(jobs)) {
            fprintf(stderr, "demq: no jobs%s%s to watch; submit some with 'demq sweep'\n",
                    o_sweep ? " in sweep " : "", o_sweep ? o_sweep : "");
            json_decref(jobs);
            rc = EXIT_DAEMON;
            break;
        }
        long long sum_done = 0, sum_total = 0, n_finished = 0, n_active = 0;
        double eta_max = -1;
        size_t i;
        json_t *j;
        if (is_tty && n_lines)
            printf("\033[%dA\033[J", n_lines); /* back to the top of the last drawing */
        n_lines = 0;
        int is_crowded = (int)json_array_size(jobs) > max_rows, n_hidden = 0;
        json_array_foreach(jobs, i, j)
        {
            long long done, total;
            job_cycles(j, &done, &total);
            const char *st = str(j, "state");
            sum_done += done;
            sum_total += total;
            n_finished += is_done_state(st);
            n_active += !strcmp(st, "queued") || !strcmp(st, "running");
            json_t *p = json_object_get(j, "progress");
            double eta = !strcmp(st, "running") ? num(p, "eta_s") : -1;
            if (eta > eta_max)
                eta_max = eta;
            char b[32], e[32];
            bar(b, 20, total ? (double)done / (double)total : 0);
            fmt_eta(e, sizeof e, eta);
            if (is_tty && is_crowded && (is_done_state(st) || n_lines >= max_rows)) {
                n_hidden++;
            } else if (is_tty) {
                printf("%5lld mu %-6.3g Gamma %-6.3g seed %-4lld %-10s [%s] %lld/%lld ETA %s\n",
                       (long long)json_integer_value(json_object_get(j, "id")), num(j, "mu"),
                       num(j, "gamma"), (long long)json_integer_value(json_object_get(j, "seed")),
                       shown_state(j), b, done, total, e);
                n_lines++;
            } else {
                char now[64];
                snprintf(now, sizeof now, "%s %lld", shown_state(j), done);
                if (strcmp(now, str(last, str(j, "key")))) {
                    printf("job %lld mu %g Gamma %g seed %lld: %s, cycle %lld/%lld, ETA %s\n",
                           (long long)json_integer_value(json_object_get(j, "id")), num(j, "mu"),
                           num(j, "gamma"),
                           (long long)json_integer_value(json_object_get(j, "seed")),
                           shown_state(j), done, total, e);
                    json_object_set_new(last, str(j, "key"), json_string(now));
                }
            }
        }
        size_t n = json_array_size(jobs);
        json_decref(jobs);
        char b[64], e[32];
        bar(b, 40, sum_total ? (double)sum_done / (double)sum_total : 0);
        fmt_eta(e, sizeof e, eta_max);
        int is_over = n_active == 0;
        if (is_tty && n_hidden) {
            printf("      (%d more jobs, finished or below)\n", n_hidden);
            n_lines++;
        }
        if (is_tty || is_over) {
            printf("%s%s: %lld/%zu jobs finished [%s] %lld/%lld cycles, ETA %s\n",
                   o_sweep ? "sweep " : "all jobs", o_sweep ? o_sweep : "", n_finished, n, b,
                   sum_done, sum_total, e);
            n_lines++;
        }
        fflush(stdout);
        if (is_over) {
            if (n_finished < (long long)n)
                printf("(%lld held: 'demq release' them to go on)\n", (long long)n - n_finished);
            break;
        }
        sleep_ms((long)(interval_s * 1000));
    }
    json_decref(last);
    return rc;
}

/* ------------------------------------------------------------------------------------------ */
/* export */

/* the job's result.json, when the state directory is on this machine (else NULL) */
static json_t *read_result(const char *dir, const char *key)
{
    char path[PATH_MAX + 64];
    snprintf(path, sizeof path, "%.3000s/jobs/%s/result.json", dir, key);
    return json_load_file(path, 0, NULL);
}

static void csv_num(FILE *f, json_t *v)
{
    if (json_is_integer(v))
        fprintf(f, "%lld", (long long)json_integer_value(v));
    else if (json_is_real(v))
        fprint_real(f, json_real_value(v));
    else if (json_is_string(v))
        fprintf(f, "%s", json_string_value(v)); /* keys, states, paths: no commas in them */
}

/* export_jobs: the per-job rows of SWEEP (or all jobs) on F, as FMT "csv" or "json" */
static int export_jobs(FILE *f, const char *sweep, const char *fmt)
{
    json_t *jobs;
    int rc = list_jobs(NULL, sweep, NULL, NULL, &jobs);
    if (rc)
        return rc;
    char dir[PATH_MAX];
    if ((rc = daemon_state_dir(dir, sizeof dir))) {
        json_decref(jobs);
        return rc;
    }
    static const char *job_cols[] = {
        "id", "key",      "state",           "mu",      "gamma", "seed",
        "n",  "pressure", "inertial_number", "attempts"};
    static const char *res_cols[] = {"cycles", "steps", "phi", "pressure_cycle_mean",
                                     "z",      "wall_s"};
    size_t nj = sizeof job_cols / sizeof job_cols[0], nr = sizeof res_cols / sizeof res_cols[0];
    json_t *rows = json_array();
    size_t i;
    json_t *j;
    json_array_foreach(jobs, i, j)
    {
        json_t *row = json_object();
        for (size_t c = 0; c < nj; c++)
            json_object_set(row, job_cols[c], json_object_get(j, job_cols[c]));
        json_t *res = read_result(dir, str(j, "key"));
        for (size_t c = 0; c < nr; c++) {
            json_t *v = json_object_get(res, res_cols[c]);
            json_object_set(row, res_cols[c] == res_cols[0] ? "cycles_done" : res_cols[c],
                            v ? v : json_null());
        }
        char jdir[PATH_MAX + 64];
        snprintf(jdir, sizeof jdir, "%.3000s/jobs/%s", dir, str(j, "key"));
        json_object_set_new(row, "dir", json_string(jdir));
        json_decref(res);
        json_array_append_new(rows, row);
    }
    json_decref(jobs);
    if (!strcmp(fmt, "json")) {
        json_t *o = json_pack("{s:o}", "jobs", rows);
        json_dumpf(o, f, JSON_INDENT(2) | JSON_REAL_PRECISION(17));
        fprintf(f, "\n");
        json_decref(o);
        return 0;
    }
    const char *names[32];
    size_t n = 0;
    for (size_t c = 0; c < nj; c++)
        names[n++] = job_cols[c];
    names[n++] = "cycles_done";
    for (size_t c = 1; c < nr; c++)
        names[n++] = res_cols[c];
    names[n++] = "dir";
    for (size_t c = 0; c < n; c++)
        fprintf(f, "%s%s", c ? "," : "", names[c]);
    fprintf(f, "\n");
    json_array_foreach(rows, i, j)
    {
        for (size_t c = 0; c < n; c++) {
            if (c)
                fprintf(f, ",");
            csv_num(f, json_object_get(j, names[c]));
        }
        fprintf(f, "\n");
    }
    json_decref(rows);
    return 0;
}

static int cmd_export(int argc, char **argv)
{
    const struct opt opts[] = {{"sweep", OPT_STR, &o_sweep, NULL},
                               {"format", OPT_STR, &o_format, NULL},
                               {NULL, 0, NULL, NULL}};
    PARSE(opts, 0);
    const char *fmt = o_format ? o_format : opt_json ? "json" : "csv";
    if (strcmp(fmt, "csv") && strcmp(fmt, "json"))
        return usage_error("--format: 'csv' or 'json', not '%s'", fmt);
    return export_jobs(stdout, o_sweep, fmt);
}

/* A plotting script of scripts/ (Python, Debian's h5py and matplotlib): $ENV, next to demq as
 * demq-NAME, or in the source tree of a build tree (build/client/demq -> scripts/NAME). Fills
 * script (empty if none is found). */
static void find_script(const char *name, const char *env_name, char *script, size_t cap)
{
    char self[PATH_MAX];
    const char *env = getenv(env_name);
    ssize_t len = readlink("/proc/self/exe", self, sizeof self - 1);
    script[0] = '\0';
    if (env && *env) {
        snprintf(script, cap, "%s", env);
    } else if (len > 0) {
        self[len] = '\0';
        char *slash = strrchr(self, '/');
        if (slash)
            *slash = '\0';
        snprintf(script, cap, "%.3000s/demq-%s", self, name);
        if (access(script, R_OK) != 0)
            snprintf(script, cap, "%.3000s/../../scripts/%s", self, name);
    }
    if (access(script, R_OK) != 0)
        script[0] = '\0';
}

/* Runs argv (argv[0] a path) and waits; stdout to /dev/null if quiet. Returns its exit status,
 * 127 if it could not be started, 128 + N if signal N ended it. */
/* calloc, or a message and exit 71 (EX_OSERR): the client cannot go on without it */
static void *xcalloc(size_t n, size_t size)
{
    void *p = calloc(n ? n : 1, size);
    if (!p) {
        fprintf(stderr, "demq: out of memory\n");
        exit(71);
    }
    return p;
}

static int run_wait(char *const argv[], int quiet)
{
    fflush(stdout);
    fflush(stderr);
    pid_t pid = fork();
    if (pid < 0)
        return 127;
    if (pid == 0) {
        if (quiet) {
            int fd = open("/dev/null", O_WRONLY);
            if (fd >= 0)
                dup2(fd, 1);
        }
        execv(argv[0], argv);
        fprintf(stderr, "demq: cannot run %s: %s\n", argv[0], strerror(errno));
        _exit(127);
    }
    int status = 0;
    if (waitpid(pid, &status, 0) < 0)
        return 127;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/* The phi(t_w) plots of the quickstart (scripts/plot-phi, $DEMQ_PLOT_PHI). Prints where the
 * plot went, or how to get one; never fails the quickstart. */
static void quickstart_plots(const char *sdir)
{
    char script[PATH_MAX + 64];
    find_script("plot-phi", "DEMQ_PLOT_PHI", script, sizeof script);
    if (!*script || access("/usr/bin/python3", X_OK) != 0) {
        printf("No plot: the plotting script (scripts/plot-phi) or /usr/bin/python3 was not "
               "found; with Debian's python3-h5py and python3-matplotlib run\n"
               "  /usr/bin/python3 scripts/plot-phi %s\n",
               sdir);
        return;
    }
    char *argv[] = {"/usr/bin/python3", script, (char *)sdir, NULL};
    if (run_wait(argv, 0) != 0)
        printf("No plot (see the message above): install Debian's python3-h5py and "
               "python3-matplotlib, then run /usr/bin/python3 %s %s\n",
               script, sdir);
}

/* ------------------------------------------------------------------------------------------ */
/* analyze */

/* analyze: demq-engine analyze on each job's directory (this machine's state directory), then,
 * for a sweep or several jobs, demq-engine analyze-sweep, then scripts/plot-analysis. The
 * daemon is only asked which jobs and where; it never reads a trajectory. */
static int cmd_analyze(int argc, char **argv)
{
    const struct opt opts[] = {{"sweep", OPT_STR, &o_sweep, NULL},
                               {"output", OPT_STR, &o_output, NULL},
                               {"transient", OPT_STR, &o_transient, NULL},
                               {"no-plot", OPT_FLAG, NULL, &o_no_plot},
                               {NULL, 0, NULL, NULL}};
    PARSE(opts, 255);
    if (!n_pos && !o_sweep)
        return usage_error("which jobs? give ids or keys, or --sweep NAME");
    if (n_pos && o_sweep)
        return usage_error("give ids or --sweep, not both");
    double transient = 0;
    if (o_transient && parse_real("transient", o_transient, &transient))
        return EXIT_USAGE;
    if (transient < 0)
        return usage_error("--transient: a number >= 0, not '%s'", o_transient);

    json_t *status;
    int rc = api("GET", "/v1/status", NULL, &status);
    if (rc)
        return rc;
    char sdir[PATH_MAX], engine[PATH_MAX];
    snprintf(sdir, sizeof sdir, "%s", str(status, "state_dir"));
    snprintf(engine, sizeof engine, "%s", str(status, "engine"));
    json_decref(status);
    if (access(engine, X_OK) != 0 || access(sdir, R_OK) != 0) {
        fprintf(stderr, "demq: the daemon's engine '%s' or state directory '%s' is not on this "
                        "machine: run demq analyze where the daemon runs\n",
                engine, sdir);
        return EXIT_FAILURE;
    }

    json_t *jobs = json_array();
    if (o_sweep) {
        json_decref(jobs);
        if ((rc = list_jobs(NULL, o_sweep, NULL, NULL, &jobs)))
            return rc;
        if (!json_array_size(jobs)) {
            fprintf(stderr, "demq: sweep '%s' has no jobs; list sweeps with 'demq ls'\n", o_sweep);
            json_decref(jobs);
            return EXIT_DAEMON;
        }
    } else {
        for (int i = 0; i < n_pos; i++) {
            json_t *r;
            if ((rc = get_job(pos[i], &r))) {
                json_decref(jobs);
                return rc;
            }
            json_array_append(jobs, json_object_get(r, "job"));
            json_decref(r);
        }
    }

    char out[PATH_MAX + 128];
    if (o_output)
        snprintf(out, sizeof out, "%s", o_output);
    else if (o_sweep)
        snprintf(out, sizeof out, "%.3000s/analysis/%s", sdir, o_sweep);
    else if (json_array_size(jobs) == 1)
        snprintf(out, sizeof out, "%.3000s/analysis/job-%s", sdir,
                 str(json_array_get(jobs, 0), "key"));
    else
        snprintf(out, sizeof out, "%.3000s/analysis/selection", sdir);

    /* one analysis per job with a trajectory */
    char **dirs = xcalloc(json_array_size(jobs) + 1, sizeof *dirs);
    size_t n_dirs = 0, n_failed = 0, i;
    json_t *j;
    json_array_foreach(jobs, i, j)
    {
        char jdir[PATH_MAX + 64], traj[PATH_MAX + 96];
        snprintf(jdir, sizeof jdir, "%.3000s/jobs/%s", sdir, str(j, "key"));
        snprintf(traj, sizeof traj, "%s/traj", jdir);
        printf("job %lld (mu %g, Gamma %g, seed %lld, %s): ",
               (long long)json_integer_value(json_object_get(j, "id")), num(j, "mu"),
               num(j, "gamma"), (long long)json_integer_value(json_object_get(j, "seed")),
               str(j, "state"));
        if (access(traj, R_OK) != 0) {
            printf("no trajectory yet, skipped\n");
            continue;
        }
        char tr[64];
        snprintf(tr, sizeof tr, "%.17g", transient);
        char *av[] = {engine, "analyze", "--job-dir", jdir, o_transient ? "--transient" : NULL,
                      tr, NULL};
        int st = run_wait(av, 1);
        if (st == 66 && !strcmp(str(j, "state"), "running")) {
            printf("no complete trajectory segment yet, skipped\n");
            continue;
        }
        if (st) {
            printf("analysis failed (exit %d, message above)\n", st);
            n_failed++;
            continue;
        }
        printf("%s/analysis.h5%s\n", jdir,
               strcmp(str(j, "state"), "running") ? "" : " (so far: the job is running)");
        dirs[n_dirs] = xcalloc(strlen(jdir) + 1, 1);
        memcpy(dirs[n_dirs++], jdir, strlen(jdir));
    }
    json_decref(jobs);

    int ret = n_failed ? EXIT_FAILURE : 0;
    char sweep_h5[PATH_MAX + 160] = "";
    if (n_dirs && (o_sweep || n_dirs > 1)) {
        char **av = xcalloc(n_dirs + 5, sizeof *av);
        size_t k = 0;
        av[k++] = engine;
        av[k++] = "analyze-sweep";
        av[k++] = "--output";
        av[k++] = out;
        for (size_t d = 0; d < n_dirs; d++)
            av[k++] = dirs[d];
        int st = run_wait(av, 1);
        free(av);
        if (st) {
            printf("sweep analysis failed (exit %d, message above)\n", st);
            ret = EXIT_FAILURE;
        } else {
            snprintf(sweep_h5, sizeof sweep_h5, "%s/sweep.h5", out);
            printf("sweep: %s/sweep.h5 and sweep.csv (phi_f, Gamma_opt, Gamma_nc, Gamma_C, "
                   "Gamma_ela per mu)\n", out);
        }
    }

    if (n_dirs && !o_no_plot) {
        char script[PATH_MAX + 64], figs[PATH_MAX + 200];
        find_script("plot-analysis", "DEMQ_PLOT_ANALYSIS", script, sizeof script);
        snprintf(figs, sizeof figs, "%s/figures", out);
        if (!*script || access("/usr/bin/python3", X_OK) != 0) {
            printf("No figures: scripts/plot-analysis or /usr/bin/python3 was not found; with "
                   "Debian's python3-h5py and python3-matplotlib run\n"
                   "  /usr/bin/python3 scripts/plot-analysis --output %s JOBDIR...\n", figs);
        } else {
            char **av = xcalloc(n_dirs + 7, sizeof *av);
            size_t k = 0;
            av[k++] = "/usr/bin/python3";
            av[k++] = script;
            av[k++] = "--output";
            av[k++] = figs;
            if (*sweep_h5) {
                av[k++] = "--sweep";
                av[k++] = sweep_h5;
            }
            for (size_t d = 0; d < n_dirs; d++)
                av[k++] = dirs[d];
            int st = run_wait(av, 1);
            free(av);
            if (st)
                printf("No figures (see the message above): install Debian's python3-h5py and "
                       "python3-matplotlib (apt-get install python3-h5py python3-matplotlib)\n");
            else
                printf("figures: %s/\n", figs);
        }
    }
    for (size_t d = 0; d < n_dirs; d++)
        free(dirs[d]);
    free(dirs);
    if (!n_dirs && !n_failed) {
        printf("nothing to analyse yet: no job has a trajectory\n");
        return EXIT_FAILURE;
    }
    return ret;
}

/* quickstart: a daemon if none answers, a small demonstration sweep, watched to the end, its
 * summary on screen and in <state-dir>/quickstart.csv, plots by quickstart_plots() (no plotting
 * in C); the summary says where each job's files are. */
static int cmd_quickstart(int argc, char **argv)
{
    const struct opt opts[] = {{"workers", OPT_STR, &o_workers, NULL},
                               {"n", OPT_STR, &o_n, NULL},
                               {"cycles", OPT_STR, &o_cycles, NULL},
                               {"packing", OPT_STR, &o_packing, NULL},
                               {NULL, 0, NULL, NULL}};
    PARSE(opts, 0);
    long long w;
    if (o_workers && (parse_int("workers", o_workers, &w) || w < 0))
        return usage_error("--workers: give a number from 0");
    if (!o_n)
        o_n = "500";
    if (!o_cycles)
        o_cycles = "10";
    o_inertial = "0.01";
    opt_json = 0; /* a summary for people; the file is for scripts */
    int rc = daemon_start(o_workers);
    if (rc)
        return rc;
    json_t *req = json_pack("{s:s, s:[f,f], s:[f,f,f], s:[i]}", "name", "quickstart", "mu", 0.1,
                            1.0, "gamma", 0.02, 0.05, 0.1, "seeds", 1);
    if (add_job_opts(req)) {
        json_decref(req);
        return EXIT_USAGE;
    }
    json_t *r;
    if ((rc = api("POST", "/v1/sweeps", req, &r)))
        return rc;
    long long n = json_integer_value(json_object_get(r, "jobs"));
    long long c = json_integer_value(json_object_get(r, "created"));
    json_decref(r);
    printf("sweep quickstart: mu 0.1 and 1, Gamma 0.02, 0.05 and 0.1, N %s, %s cycles, I 0.01: "
           "%lld jobs, %lld new, %lld already existed\n",
           o_n, o_cycles, n, c, n - c);
    char *wargv[] = {"watch", "--sweep", "quickstart", NULL};
    o_sweep = NULL;
    if ((rc = cmd_watch(3, wargv)))
        return rc;
    json_t *jobs;
    if ((rc = list_jobs(NULL, "quickstart", NULL, NULL, &jobs)))
        return rc;
    char dir[PATH_MAX], csv[PATH_MAX + 32];
    if ((rc = daemon_state_dir(dir, sizeof dir))) {
        json_decref(jobs);
        return rc;
    }
    snprintf(csv, sizeof csv, "%.3000s/quickstart.csv", dir);
    FILE *f = fopen(csv, "w");
    if (!f || export_jobs(f, "quickstart", "csv") || fclose(f)) {
        fprintf(stderr, "demq: cannot write '%s': %s\n", csv, strerror(errno));
        json_decref(jobs);
        return EXIT_DAEMON;
    }
    printf("\n");
    print_header();
    size_t i;
    json_t *j;
    long long n_ok = 0;
    json_array_foreach(jobs, i, j)
    {
        print_row(j);
        n_ok += !strcmp(str(j, "state"), "succeeded");
    }
    json_decref(jobs);
    printf("\n%lld of %lld jobs succeeded. Summary: %s\n"
           "Each job's files (params.json, result.json, traj/ H5MD trajectory, checkpoints/,\n"
           "attempts/*.log): %s/jobs/<key>/ ('demq show ID' prints the directory).\n"
           "The daemon keeps running: 'demq daemon status', 'demq daemon stop'.\n",
           n_ok, n, csv, dir);
    quickstart_plots(dir);
    return n_ok == n ? 0 : EXIT_DAEMON;
}

/* ------------------------------------------------------------------------------------------ */

#define COMMON_HELP                                                                                \
    "\nCommon options: --socket PATH, --state-dir DIR (else $DEMQ_SOCKET, $DEMQ_STATE,\n"          \
    "./demq-state), --json, --help.\n"

static const struct cmd cmds[] = {
    {"submit", cmd_submit, "submit one job",
     "usage: demq submit --mu X --gamma X --seed N [--n N] [--cycles N | --strain X]\n"
     "                   [--pressure X] [--inertial-number X] [--priority N] [--packing FILE]\n"
     "                   [--hires-cycles LIST] [--sweep NAME]\n"
     "Submits one point; the same point again is the existing job.\n"
     "example: demq submit --mu 0.1 --gamma 0.05 --seed 1 --n 256 --cycles 3\n" COMMON_HELP},
    {"sweep", cmd_sweep, "submit a grid mu x Gamma x seeds",
     "usage: demq sweep --name NAME --mu LIST --gamma LIST --seeds LIST [job options of submit]\n"
     "LIST: values separated by commas; --seeds also takes ranges (1-5,8). Prints how many\n"
     "jobs are new and how many existed.\n"
     "example: demq sweep --name fig2 --mu 0,0.1,1 --gamma 0.01,0.02 --seeds 1-5\n" COMMON_HELP},
    {"ls", cmd_ls, "list jobs",
     "usage: demq ls [--state S] [--sweep NAME] [--mu X] [--gamma X] [--json]\n"
     "A table: id, key, mu, Gamma, seed, state, cycle/total, phi, rate (steps/s), ETA.\n"
     "S: queued, running, succeeded, failed, cancelled, held.\n"
     "example: demq ls --sweep fig2 --state running\n" COMMON_HELP},
    {"show", cmd_show, "one job: parameters, attempts, progress, paths",
     "usage: demq show ID [--json]\nID: the id of 'demq ls' or the 16-digit key.\n"
     "example: demq show 3\n" COMMON_HELP},
    {"watch", cmd_watch, "follow progress until the jobs are done",
     "usage: demq watch [--sweep NAME] [--interval SEC]\n"
     "Progress bars per job and overall, redrawn in place on a terminal; one line per change\n"
     "otherwise. Exits when no watched job is queued or running.\n"
     "example: demq watch --sweep fig2\n" COMMON_HELP},
    {"cancel", cmd_cancel, "cancel jobs",
     "usage: demq cancel ID... | --sweep NAME\n"
     "A running job checkpoints and stops. With --sweep, jobs already finished are skipped.\n"
     "example: demq cancel 3 4\n" COMMON_HELP},
    {"hold", cmd_hold, "hold jobs (a running one checkpoints)",
     "usage: demq hold ID... | --sweep NAME\nexample: demq hold --sweep fig2\n" COMMON_HELP},
    {"release", cmd_release, "release held jobs",
     "usage: demq release ID... | --sweep NAME\nexample: demq release --sweep fig2\n" COMMON_HELP},
    {"retry", cmd_retry, "queue failed or cancelled jobs again",
     "usage: demq retry ID... | --sweep NAME\nexample: demq retry 7\n" COMMON_HELP},
    {"priority", cmd_priority, "set jobs' priority (higher first)",
     "usage: demq priority N ID... | demq priority N --sweep NAME\n"
     "example: demq priority 10 3 4\n" COMMON_HELP},
    {"logs", cmd_logs, "print an attempt's log",
     "usage: demq logs ID [--attempt N] [--follow]\n"
     "The engine's stderr of attempt N (default the last), read from the daemon's state\n"
     "directory (this machine only); --follow waits for more while the attempt runs.\n"
     "example: demq logs 3 --follow\n" COMMON_HELP},
    {"export", cmd_export, "per-job summaries as CSV or JSON",
     "usage: demq export [--sweep NAME] [--format csv|json]\n"
     "One row per job: its parameters and state, and, for finished jobs, the final observables\n"
     "of result.json (phi, pressure over the last cycle, Z, wall time). Per-cycle observables\n"
     "are not exported: they live in each job's trajectory (the 'dir' column).\n"
     "example: demq export --sweep fig2 > fig2.csv\n" COMMON_HELP},
    {"analyze", cmd_analyze, "the paper's observables and figures of jobs or a sweep",
     "usage: demq analyze ID... | --sweep NAME [--output DIR] [--transient X] [--no-plot]\n"
     "Runs 'demq-engine analyze' on each job that has a trajectory (a running job: the cycles\n"
     "so far), writing JOB_DIR/analysis.h5 and analysis-cycles.csv (schema/analysis.md); for a\n"
     "sweep or several jobs also 'demq-engine analyze-sweep' into DIR/sweep.h5 and sweep.csv\n"
     "(phi_f, Gamma_opt, Gamma_nc, Gamma_C, Gamma_ela per mu; docs/analysis.md); then draws\n"
     "the paper's panels with scripts/plot-analysis into DIR/figures/ (Debian's\n"
     "python3-matplotlib and python3-h5py; without them it says how to get them).\n"
     "DIR defaults to <state-dir>/analysis/NAME (or job-KEY, or selection). --transient X:\n"
     "the G_s window starts at t_w Gamma >= X (default 20, the paper's; short runs need less).\n"
     "Runs where the daemon runs: it reads the state directory's files.\n"
     "example: demq analyze --sweep fig2\n" COMMON_HELP},
    {"quickstart", cmd_quickstart, "a daemon, a small demonstration sweep, watched, summarised",
     "usage: demq quickstart [--workers N] [--n 500] [--cycles 10] [--packing FILE]\n"
     "Starts a daemon on the state directory if none answers, submits the sweep 'quickstart'\n"
     "(mu 0.1 and 1, Gamma 0.02, 0.05, 0.1, seed 1, N 500, 10 cycles, I = 0.01: a few minutes\n"
     "on 2 cores), watches it, prints a summary table and writes it to\n"
     "<state-dir>/quickstart.csv (one row per job, as 'demq export'), and draws phi(t_w)\n"
     "with scripts/plot-phi (Debian's python3-matplotlib and python3-h5py) into\n"
     "<state-dir>/phi.png and each job's phi.png; without them it says how to get them.\n"
     "example: demq quickstart\n" COMMON_HELP},
    {"daemon", cmd_daemon, "start, stop or ask the daemon",
     "usage: demq daemon start [--workers N] | stop | status\n"
     "start: runs demqd (beside demq, ../daemon/, or $DEMQD) in the background on the state\n"
     "directory and waits until it answers. stop: SIGTERM; workers checkpoint; waits until it\n"
     "has exited. status: the daemon and its job counts.\n"
     "example: demq daemon start --workers 2\n" COMMON_HELP},
};

static void main_help(FILE *f)
{
    fprintf(f, "usage: demq COMMAND [OPTIONS]\n\nCommands:\n");
    for (size_t i = 0; i < sizeof cmds / sizeof cmds[0]; i++)
        fprintf(f, "  %-11s %s\n", cmds[i].name, cmds[i].summary);
    fprintf(f, "\nThe daemon is found at --socket PATH, $DEMQ_SOCKET, --state-dir DIR/demqd.sock,\n"
               "$DEMQ_STATE/demqd.sock or ./demq-state/demqd.sock. 'demq COMMAND --help' for "
               "more.\n"
               "Exit status: 0 ok, 1 failure reported by the daemon, 2 usage, 69 no daemon.\n"
               "example: demq daemon start && demq sweep --name s --mu 0,1 --gamma 0.05 "
               "--seeds 1-2 && demq watch\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        main_help(stderr);
        return EXIT_USAGE;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") || !strcmp(argv[1], "help")) {
        main_help(stdout);
        return 0;
    }
    for (size_t i = 0; i < sizeof cmds / sizeof cmds[0]; i++) {
        if (strcmp(argv[1], cmds[i].name))
            continue;
        cur_cmd = &cmds[i];
        curl_global_init(CURL_GLOBAL_NOTHING);
        int rc = cmds[i].fn(argc - 1, argv + 1);
        if (curl)
            curl_easy_cleanup(curl);
        curl_global_cleanup();
        return rc;
    }
    fprintf(stderr, "demq: '%s' is not a command; see 'demq --help'\n", argv[1]);
    return EXIT_USAGE;
}
