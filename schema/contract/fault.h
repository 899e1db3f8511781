/* fault.h - named failure points, the test seam of every program (STYLE.md): where a system
 * call can fail, `DEMQ_FAULT_POINT("ckpt.fsync")` asks whether the test wants it to fail here.
 * Built with -DDEMQ_FAULTS=ON (the sanitizer build of scripts/test), the points read the
 * environment variable DEMQ_FAULT once:
 *
 *     DEMQ_FAULT=NAME:ACTION[:N[:COUNT]][,NAME:ACTION[:N[:COUNT]]...]
 *
 * ACTION is an errno name (ENOSPC, EIO, ENOMEM, EACCES, EDQUOT, EMFILE): the point fails with
 * it from its Nth hit on (default 1), COUNT times (default: every time after) - or `crash`:
 * the process kills itself with SIGKILL at the Nth hit, as a power cut would. Without DEMQ_FAULTS
 * every point is the constant 0 and costs nothing. The names in use are listed in schema/README.md.
 */
#ifndef DEMQ_FAULT_H
#define DEMQ_FAULT_H

#ifdef DEMQ_FAULTS
/* 0, or the errno the test asked this point to fail with (it may not return: crash) */
int demq_fault_hit(const char *name);
#define DEMQ_FAULT_POINT(name) demq_fault_hit(name)
#else
#define DEMQ_FAULT_POINT(name) 0
#endif

#endif
