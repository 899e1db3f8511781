/* where.c - where the daemon is. The socket is the first of: --socket, $DEMQ_SOCKET,
 * --state-dir, $DEMQ_STATE (DIR/demqd.sock), the config file's socket or state-dir, the
 * per-user default $XDG_STATE_HOME/demq or ~/.local/state/demq. The state directory (where
 * 'demq daemon start' puts a daemon) is the first of the same rules without the socket ones.
 * The rule that gave the socket is kept for 'demq daemon status'. Nothing is created here.
 *
 * The config file, $XDG_CONFIG_HOME/demq/config or ~/.config/demq/config, has lines
 * "key = value" (keys state-dir and socket; values absolute paths or ~/...), blank lines and
 * "#" comments. A malformed file is a usage error, as git treats a bad config. */
#include "demq.h"

#include <ctype.h>
#include <errno.h>
#include <pwd.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

struct config {
    char path[PATH_MAX];
    char state_dir[PATH_MAX], socket[PATH_MAX]; /* "" if not set */
};

static const char *home_dir(void)
{
    const char *h = getenv("HOME");
    if (h && *h)
        return h;
    struct passwd *pw = getpwuid(getuid());
    return pw && pw->pw_dir ? pw->pw_dir : "/";
}

/* $VAR/tail if $VAR is set (XDG says: and absolute), else ~/home_tail/tail */
static int xdg_path(char *out, size_t cap, const char *var, const char *home_tail, const char *tail)
{
    const char *x = getenv(var);
    int n = x && x[0] == '/' ? snprintf(out, cap, "%s/%s", x, tail)
                             : snprintf(out, cap, "%s/%s/%s", home_dir(), home_tail, tail);
    return n < 0 || (size_t)n >= cap ? -ENAMETOOLONG : 0;
}

static char *trim(char *s)
{
    while (isspace((unsigned char)*s))
        s++;
    size_t n = strlen(s);
    while (n && isspace((unsigned char)s[n - 1]))
        s[--n] = 0;
    return s;
}

/* one "key = value" line into c: 0, or a message and DEMQ_RC_USAGE */
static int config_line(struct config *c, char *line, int line_no)
{
    char *hash = strchr(line, '#'), *eq = strchr(line, '=');
    if (hash)
        *hash = 0;
    char *key = trim(line);
    if (!*key)
        return 0;
    if (!eq || (hash && eq > hash)) {
        fprintf(stderr, "demq: config '%s' line %d: not 'key = value'\n", c->path, line_no);
        return DEMQ_RC_USAGE;
    }
    *eq = 0;
    key = trim(line);
    char *val = trim(eq + 1), *dst = !strcmp(key, "state-dir") ? c->state_dir
                                     : !strcmp(key, "socket")  ? c->socket
                                                               : NULL;
    if (!dst) {
        fprintf(stderr, "demq: config '%s' line %d: unknown key '%s' (state-dir or socket)\n",
                c->path, line_no, key);
        return DEMQ_RC_USAGE;
    }
    int n = !strncmp(val, "~/", 2) ? snprintf(dst, PATH_MAX, "%s/%s", home_dir(), val + 2)
                                   : snprintf(dst, PATH_MAX, "%s", val);
    if (dst[0] != '/' || n >= PATH_MAX) {
        fprintf(stderr, "demq: config '%s' line %d: %s must be an absolute path or ~/...\n",
                c->path, line_no, key);
        return DEMQ_RC_USAGE;
    }
    return 0;
}

/* the config file, if there is one */
static int read_config(struct config *c)
{
    memset(c, 0, sizeof *c);
    if (xdg_path(c->path, sizeof c->path, "XDG_CONFIG_HOME", ".config", "demq/config"))
        return 0;
    FILE *f = fopen(c->path, "r");
    if (!f && errno == ENOENT)
        return 0;
    if (!f) {
        fprintf(stderr, "demq: cannot read config '%s': %s\n", c->path, strerror(errno));
        return DEMQ_RC_USAGE;
    }
    char line[PATH_MAX + 64];
    int rc = 0;
    for (int no = 1; !rc && fgets(line, sizeof line, f); no++)
        rc = config_line(c, line, no);
    fclose(f);
    return rc;
}

static const char *env(const char *name)
{
    const char *v = getenv(name);
    return v && *v ? v : NULL;
}

static int set(char *out, size_t cap, const char *a, const char *b)
{
    int n = snprintf(out, cap, "%s%s", a, b);
    return n < 0 || (size_t)n >= cap ? -ENAMETOOLONG : 0;
}

/* the state directory and the rule that gave it */
static int resolve_state_dir(struct demq_ctx *ctx, const struct config *c, char *rule, size_t cap)
{
    if (ctx->state_dir_opt) {
        snprintf(rule, cap, "--state-dir");
        return set(ctx->state_dir, sizeof ctx->state_dir, ctx->state_dir_opt, "");
    }
    if (env("DEMQ_STATE")) {
        snprintf(rule, cap, "$DEMQ_STATE");
        return set(ctx->state_dir, sizeof ctx->state_dir, env("DEMQ_STATE"), "");
    }
    if (c->state_dir[0]) {
        snprintf(rule, cap, "state-dir in %s", c->path);
        return set(ctx->state_dir, sizeof ctx->state_dir, c->state_dir, "");
    }
    snprintf(rule, cap, "the per-user default (%s)",
             env("XDG_STATE_HOME") ? "$XDG_STATE_HOME/demq" : "~/.local/state/demq");
    return xdg_path(ctx->state_dir, sizeof ctx->state_dir, "XDG_STATE_HOME", ".local/state",
                    "demq");
}

int demq_resolve_daemon(struct demq_ctx *ctx)
{
    struct config c;
    int rc = 0;
    memset(&c, 0, sizeof c);
    if (!ctx->state_dir_opt && !env("DEMQ_STATE") && (rc = read_config(&c)))
        return rc;
    char state_rule[PATH_MAX + 64];
    rc = resolve_state_dir(ctx, &c, state_rule, sizeof state_rule);
    ctx->has_own_socket = 1;
    if (!rc && ctx->socket_opt) {
        snprintf(ctx->found_by, sizeof ctx->found_by, "--socket");
        rc = set(ctx->socket, sizeof ctx->socket, ctx->socket_opt, "");
    } else if (!rc && env("DEMQ_SOCKET")) {
        snprintf(ctx->found_by, sizeof ctx->found_by, "$DEMQ_SOCKET");
        rc = set(ctx->socket, sizeof ctx->socket, env("DEMQ_SOCKET"), "");
    } else if (!rc && c.socket[0] && !ctx->state_dir_opt && !env("DEMQ_STATE")) {
        snprintf(ctx->found_by, sizeof ctx->found_by, "socket in %s", c.path);
        rc = set(ctx->socket, sizeof ctx->socket, c.socket, "");
    } else if (!rc) {
        ctx->has_own_socket = 0;
        snprintf(ctx->found_by, sizeof ctx->found_by, "%s", state_rule);
        rc = set(ctx->socket, sizeof ctx->socket, ctx->state_dir, "/demqd.sock");
    }
    if (rc) {
        fprintf(stderr, "demq: the daemon's path is too long\n");
        return DEMQ_RC_USAGE;
    }
    return 0;
}
