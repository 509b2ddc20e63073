// SPDX-License-Identifier: MIT
/// SIGINT/SIGTERM/SIGHUP taken by a watcher thread (dctcal/interrupt.h).
#include "dctcal/interrupt.h"

#include <pthread.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "base/mpi_launch.h"
#include "dctcal/outputs.h"

static volatile sig_atomic_t interrupted = 0;
static volatile sig_atomic_t deferred = 0;
static pthread_mutex_t children_mutex = PTHREAD_MUTEX_INITIALIZER;
static pid_t child = 0;

static void stop_signals(sigset_t *set)
{
    sigemptyset(set);
    sigaddset(set, SIGINT);
    sigaddset(set, SIGTERM);
    sigaddset(set, SIGHUP);
}

/// Kills and reaps the child, removes the staged outputs, exits 1. Never returns; the locks
/// it takes are kept so that nothing else starts a child or a commit meanwhile.
static void stop_now(int sig)
{
    pthread_mutex_lock(&children_mutex);
    if (child > 0) {
        kill(child, SIGKILL);
        waitpid(child, NULL, 0);
        child = 0;
    }
    const char *dir = dct_outputs_abandon_for_exit();
    if (dir) {
        fprintf(stderr, "dctcal: stopped by signal %d (%s): no result file was written to %s\n", sig,
                sig == SIGINT    ? "SIGINT"
                : sig == SIGTERM ? "SIGTERM"
                                 : "SIGHUP",
                dir);
    } else {
        fprintf(stderr, "dctcal: stopped by signal %d\n", sig);
    }
    _exit(1);
}

static void *watch(void *arg)
{
    (void)arg;
    sigset_t set;
    stop_signals(&set);
    for (;;) {
        int sig = 0;
        if (sigwait(&set, &sig) != 0) {
            continue;
        }
        bool first = __atomic_exchange_n(&interrupted, 1, __ATOMIC_ACQ_REL) == 0;
        if (__atomic_load_n(&deferred, __ATOMIC_ACQUIRE) && first) {
            if (dct_launched_rank() == 0) // under mpirun every rank gets the signal: rank 0 says it
                fprintf(stderr, "dctcal: stopping after the evaluations in flight (signal again to stop at once)\n");
            continue;
        }
        stop_now(sig);
    }
    return NULL;
}

dct_status dct_interrupt_install(void)
{
    // A file past RLIMIT_FSIZE: the write fails with EFBIG and the run reports it like a
    // full disk (exit 1, message, staging removed) instead of dying silently of SIGXFSZ.
    // gnuplot inherits the ignored signal and fails the same way.
    signal(SIGXFSZ, SIG_IGN);
    sigset_t set;
    stop_signals(&set);
    if (pthread_sigmask(SIG_BLOCK, &set, NULL) != 0) {
        return DCT_ERR_IO;
    }
    pthread_t thread;
    if (pthread_create(&thread, NULL, watch, NULL) != 0) {
        pthread_sigmask(SIG_UNBLOCK, &set, NULL);
        return DCT_ERR_IO;
    }
    pthread_detach(thread);
    return DCT_OK;
}

volatile sig_atomic_t *dct_interrupt_flag(void)
{
    return &interrupted;
}

void dct_interrupt_defer(bool on)
{
    __atomic_store_n(&deferred, on ? 1 : 0, __ATOMIC_RELEASE);
}

void dct_interrupt_children_lock(void)
{
    pthread_mutex_lock(&children_mutex);
}

void dct_interrupt_children_unlock(void)
{
    pthread_mutex_unlock(&children_mutex);
}

void dct_interrupt_set_child(pid_t pid)
{
    child = pid;
}
