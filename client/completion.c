/* completion.c - demq --completion bash|zsh: the shell completion script, made from the command
 * table and each command's own option table (the parser's describe mode), so it cannot drift
 * from what the commands take. Sweep names are completed by asking 'demq sweeps'. The few
 * option values worth completing (files, states, columns) are listed here. */
#include "demq.h"

#include <string.h>

/* what follows an option: "f" a file, "d" a directory, "s" a sweep, else a list of words */
static const struct hint {
    const char *cmd, *opt, *what; /* cmd NULL: any command */
} hints[] = {
    {NULL, "socket", "f"},
    {NULL, "state-dir", "d"},
    {NULL, "packing", "f"},
    {NULL, "sweep", "s"},
    {"analyze", "output", "d"},
    {"sweep", "file", "f"},
    {"ls", "state", "queued starting running succeeded failed cancelled held"},
    {"ls", "format",
     "id key mu gamma seed state cycles phi rate eta priority sweep n pressure inertial "
     "attempts failures executor slurm node"},
    {"ls", "executor", "local slurm"},
    {"export", "format", "csv json"},
};

/* the words of a command's positional arguments, if they are a fixed set */
static const char *positional_words(const char *cmd)
{
    return !strcmp(cmd, "daemon") ? "start stop status" : NULL;
}

static const char *hint_of(const char *cmd, const char *opt)
{
    for (size_t i = 0; i < sizeof hints / sizeof hints[0]; i++)
        if ((!hints[i].cmd || !strcmp(hints[i].cmd, cmd)) && !strcmp(hints[i].opt, opt))
            return hints[i].what;
    return NULL;
}

/* the command's options, from its own table */
static void describe_cmd(const struct demq_cmd *cmd, struct demq_ctx *ctx)
{
    char *argv[] = {(char *)cmd->name, NULL};
    memset(ctx, 0, sizeof *ctx);
    ctx->cmd = cmd;
    ctx->is_describe = 1;
    cmd->fn(ctx, 1, argv);
}

/* s in single quotes for a shell: ' becomes '\'' */
static void put_quoted(const char *s)
{
    putchar('\'');
    for (; *s; s++)
        fputs(*s == '\'' ? "'\\''" : (char[]){*s, 0}, stdout);
    putchar('\'');
}

/* ---- bash ------------------------------------------------------------------------------- */

static void bash_values(const struct demq_cmd *cmd, const struct demq_ctx *ctx)
{
    for (int k = 0; k < ctx->n_desc; k++) {
        const char *h = hint_of(cmd->name, ctx->desc[k].name);
        if (!ctx->desc[k].has_value)
            continue;
        printf("    %s:--%s) ", cmd->name, ctx->desc[k].name);
        if (!h)
            printf("return ;;\n");
        else if (!strcmp(h, "f") || !strcmp(h, "d"))
            printf("COMPREPLY=($(compgen -%s -- \"$cur\")); return ;;\n", h);
        else if (!strcmp(h, "s"))
            printf("COMPREPLY=($(compgen -W \"$(_demq_sweeps)\" -- \"$cur\")); return ;;\n");
        else
            printf("COMPREPLY=($(compgen -W \"%s\" -- \"$cur\")); return ;;\n", h);
    }
}

static void bash_words(const struct demq_cmd *cmd, const struct demq_ctx *ctx)
{
    printf("    %s) words=\"", cmd->name);
    for (int k = 0; k < ctx->n_desc; k++)
        printf("--%s ", ctx->desc[k].name);
    const char *p = positional_words(cmd->name);
    printf("--socket --state-dir%s --help%s%s\" ;;\n", cmd->no_json ? "" : " --json", p ? " " : "",
           p ? p : "");
}

static void bash(const struct demq_cmd *cmds, size_t n)
{
    struct demq_ctx ctx;
    printf("# bash completion of demq, made by 'demq --completion bash' from its command table\n"
           "_demq_sweeps() { demq sweeps 2>/dev/null | awk 'NR > 1 && $1 != \"(no\" "
           "{ print $1 }'; }\n"
           "_demq() {\n"
           "    local cur=${COMP_WORDS[COMP_CWORD]} prev=${COMP_WORDS[COMP_CWORD-1]} cmd= "
           "words i\n"
           "    for ((i = 1; i < COMP_CWORD; i++)); do\n"
           "        case ${COMP_WORDS[i]} in\n"
           "        --socket | --state-dir) ((i++)) ;;\n"
           "        -*) ;;\n"
           "        *) cmd=${COMP_WORDS[i]}; break ;;\n"
           "        esac\n"
           "    done\n"
           "    case $cmd:$prev in\n"
           "    *:--socket) COMPREPLY=($(compgen -f -- \"$cur\")); return ;;\n"
           "    *:--state-dir) COMPREPLY=($(compgen -d -- \"$cur\")); return ;;\n");
    for (size_t i = 0; i < n; i++) {
        describe_cmd(&cmds[i], &ctx);
        bash_values(&cmds[i], &ctx);
    }
    printf("    esac\n    case $cmd in\n    \"\") words=\"");
    for (size_t i = 0; i < n; i++)
        printf("%s ", cmds[i].name);
    printf("help --socket --state-dir --json --help --version\" ;;\n    help) words=\"");
    for (size_t i = 0; i < n; i++)
        printf("%s%s", i ? " " : "", cmds[i].name);
    printf("\" ;;\n");
    for (size_t i = 0; i < n; i++) {
        describe_cmd(&cmds[i], &ctx);
        bash_words(&cmds[i], &ctx);
    }
    printf("    esac\n"
           "    COMPREPLY=($(compgen -W \"$words\" -- \"$cur\"))\n"
           "}\n"
           "complete -F _demq demq\n");
}

/* ---- zsh -------------------------------------------------------------------------------- */

static void zsh_option(const struct demq_cmd *cmd, const struct demq_opt_desc *o)
{
    const char *h = o->has_value ? hint_of(cmd->name, o->name) : NULL;
    printf(" '--%s", o->name);
    if (!o->has_value)
        printf("'");
    else if (!h)
        printf(":value: '");
    else if (!strcmp(h, "f"))
        printf(":file:_files'");
    else if (!strcmp(h, "d"))
        printf(":directory:_directories'");
    else if (!strcmp(h, "s"))
        printf(":sweep:_demq_sweeps'");
    else
        printf(":value:(%s)'", h);
}

static void zsh_command(const struct demq_cmd *cmd, const struct demq_ctx *ctx)
{
    printf("    %s) _arguments %s", cmd->name, cmd->no_json ? "$globals_no_json" : "$globals");
    for (int k = 0; k < ctx->n_desc; k++)
        zsh_option(cmd, &ctx->desc[k]);
    const char *p = positional_words(cmd->name);
    if (p)
        printf(" '1:action:(%s)'", p);
    else
        printf(" '*:argument: '");
    printf(" && ret=0 ;;\n");
}

static void zsh(const struct demq_cmd *cmds, size_t n)
{
    struct demq_ctx ctx;
    printf("#compdef demq\n"
           "# zsh completion of demq, made by 'demq --completion zsh' from its command table\n"
           "_demq_sweeps() {\n"
           "  local -a s\n"
           "  s=(${(f)\"$(demq sweeps 2>/dev/null | awk 'NR > 1 && $1 != \"(no\" "
           "{ print $1 }')\"})\n"
           "  compadd -a s\n"
           "}\n"
           "_demq() {\n"
           "  local curcontext=$curcontext state line ret=1\n"
           "  local -a commands globals globals_no_json\n"
           "  globals_no_json=('--socket:socket:_files' '--state-dir:directory:_directories' "
           "'--help')\n"
           "  globals=($globals_no_json '--json')\n"
           "  commands=(");
    for (size_t i = 0; i < n; i++) {
        char item[256];
        snprintf(item, sizeof item, "%s:%s", cmds[i].name, cmds[i].summary);
        printf("%s", i ? " " : "");
        put_quoted(item);
    }
    printf(" 'help:the help of a command')\n"
           "  _arguments -C $globals '--version' '1:command:->command' "
           "'*::argument:->argument' && ret=0\n"
           "  case $state in\n"
           "  command) _describe -t commands 'demq command' commands && ret=0 ;;\n"
           "  argument)\n"
           "    case $line[1] in\n"
           "    help) _arguments '1:command:(");
    for (size_t i = 0; i < n; i++)
        printf("%s%s", i ? " " : "", cmds[i].name);
    printf(")' && ret=0 ;;\n");
    for (size_t i = 0; i < n; i++) {
        describe_cmd(&cmds[i], &ctx);
        zsh_command(&cmds[i], &ctx);
    }
    printf("    esac ;;\n  esac\n  return ret\n}\n_demq \"$@\"\n");
}

int demq_completion(const char *shell, const struct demq_cmd *cmds, size_t n_cmds)
{
    if (!strcmp(shell, "bash"))
        bash(cmds, n_cmds);
    else if (!strcmp(shell, "zsh"))
        zsh(cmds, n_cmds);
    else {
        fprintf(stderr, "demq: --completion: 'bash' or 'zsh', not '%s'; see 'demq --help'\n",
                shell);
        return DEMQ_RC_USAGE;
    }
    return 0;
}
