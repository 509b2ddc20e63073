// SPDX-License-Identifier: MIT
/// The calibration batch over MPI ranks (batch_mpi.h, docs/mpi.md).
#include "calibrate/batch_mpi.h"

#include <math.h>
#include <mpi.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "base/clock.h"
#include "base/mpi_launch.h"
#include "calibrate/task_wire.h"
#include "dctcal/interrupt.h"

/// Message tags. Per pair of ranks MPI delivers in order, so a task's evaluations reach the
/// master's store before its result does.
enum {
    TAG_TASK = 1, ///< master -> worker: task index, warm-start results, stored records (resume)
    TAG_EVAL,     ///< worker -> master: one evaluation record as it completes
    TAG_DONE,     ///< worker -> master: task index, scratch-store failure flag, the result
    TAG_HALT,     ///< master -> worker: stop the running task at its next evaluation
    TAG_STOP      ///< master -> worker: no more tasks
};

/// Sequential MUMPS (Ipopt's linear solver, libdmumps_seq) exports stubs named MPI_Init,
/// MPI_Comm_rank, MPI_Finalize and MPI_Wtime, found before Open MPI's: its MPI_Comm_rank says
/// rank 0 on every rank. These calls therefore go to Open MPI's profiling names, which only
/// the real library defines.
#define MPI_Comm_rank PMPI_Comm_rank
#define MPI_Finalize  PMPI_Finalize

static bool mpi_started;

bool dct_mpi_begin(int *rank, int *size)
{
    *rank = 0;
    *size = 1;
    // Only under a launcher: a plain dctcal run never pays MPI's start-up (results/scaling.md).
    if (!dct_launched_by_mpi()) {
        return false;
    }
    int provided = 0;
    MPI_Init_thread(NULL, NULL, MPI_THREAD_FUNNELED, &provided);
    mpi_started = true;
    MPI_Comm_rank(MPI_COMM_WORLD, rank);
    MPI_Comm_size(MPI_COMM_WORLD, size);
    return *size > 1;
}

int dct_mpi_agree(int rc)
{
    int all = rc;
    MPI_Allreduce(&rc, &all, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    return all;
}

void dct_mpi_end(void)
{
    if (mpi_started) {
        MPI_Finalize();
        mpi_started = false;
    }
}

static void pause_briefly(void)
{
    struct timespec ts = {0, 500000L}; // 0.5 ms: an idle rank polls without holding a core
    nanosleep(&ts, NULL);
}

static void send_buffer(const dct_wire_buffer *w, int dest, int tag)
{
    MPI_Send(w->data, (int)w->size, MPI_BYTE, dest, tag, MPI_COMM_WORLD);
}

/// Receives the probed message into a malloc'ed buffer (NULL on no memory: the message is
/// still taken off the queue, the caller fails the job).
static unsigned char *receive(const MPI_Status *probed, int *size)
{
    MPI_Get_count(probed, MPI_BYTE, size);
    unsigned char *data = malloc(*size > 0 ? (size_t)*size : 1u);
    unsigned char dummy;
    MPI_Recv(data ? data : &dummy, data ? *size : 0, MPI_BYTE, probed->MPI_SOURCE, probed->MPI_TAG, MPI_COMM_WORLD,
             MPI_STATUS_IGNORE);
    return data;
}

static const char *fidelity_name(dct_fidelity f)
{
    return f == DCT_FIDELITY_FULL ? "full" : "fast";
}

/* ---- the worker ---- */

typedef struct worker_state {
    const char *problem_key;
    dct_wire_buffer out;
} worker_state;

/// The scratch store's hook: each committed record goes to the master's store at once, and a
/// halt from the master is noticed between evaluations.
static void forward_record(void *user, const char *problem, const char *stage, const dct_eval *e)
{
    worker_state *ws = user;
    (void)problem; // the master's key: the same on every rank
    ws->out.size = 0;
    if (dct_wire_pack_eval(&ws->out, stage, e) == DCT_OK) {
        send_buffer(&ws->out, 0, TAG_EVAL);
    }
    int halt = 0;
    MPI_Iprobe(0, TAG_HALT, MPI_COMM_WORLD, &halt, MPI_STATUS_IGNORE);
    if (halt) {
        MPI_Recv(NULL, 0, MPI_BYTE, 0, TAG_HALT, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        *dct_interrupt_flag() = 1;
    }
}

/// Reads a TAG_TASK message into the tasks (warm-start results) and the scratch store
/// (stored records, hook off); returns the task index or SIZE_MAX for a bad message.
static size_t take_task(const unsigned char *d, size_t n, dct_calib_task *tasks, size_t task_count,
                        dct_evalstore *scratch, const char *problem_key)
{
    size_t pos = 0, used = 0;
    unsigned long long k = 0, n_warm = 0, n_rec = 0, j = 0;
    if (dct_wire_unpack_u64(d, n, &k, &used) != DCT_OK || k >= task_count) return SIZE_MAX;
    pos += used;
    if (dct_wire_unpack_u64(d + pos, n - pos, &n_warm, &used) != DCT_OK) return SIZE_MAX;
    pos += used;
    for (unsigned long long i = 0; i < n_warm; ++i) {
        if (dct_wire_unpack_u64(d + pos, n - pos, &j, &used) != DCT_OK || j >= task_count) return SIZE_MAX;
        pos += used;
        if (dct_wire_unpack_result(d + pos, n - pos, &tasks[j], &used) != DCT_OK) return SIZE_MAX;
        pos += used;
        tasks[j].done = true;
    }
    if (dct_wire_unpack_u64(d + pos, n - pos, &n_rec, &used) != DCT_OK) return SIZE_MAX;
    pos += used;
    dct_evalstore_set_put_hook(scratch, NULL, NULL);
    for (unsigned long long i = 0; i < n_rec; ++i) {
        char label[DCT_WIRE_LABEL_MAX];
        dct_eval e;
        if (dct_wire_unpack_eval(d + pos, n - pos, label, sizeof label, &e, &used) != DCT_OK ||
            dct_evalstore_put(scratch, problem_key, label, &e) != DCT_OK) {
            return SIZE_MAX;
        }
        pos += used;
    }
    return (size_t)k;
}

/// The scratch store: a private file under TMPDIR (node-local on a cluster), removed at the end.
static dct_evalstore *open_scratch(char dir[256], char *msg, size_t msg_size)
{
    const char *tmp = getenv("TMPDIR");
    snprintf(dir, 256, "%.200s/dctcal-rank-XXXXXX", tmp && *tmp ? tmp : "/tmp");
    if (!mkdtemp(dir)) {
        snprintf(msg, msg_size, "cannot make a scratch folder %s", dir);
        return NULL;
    }
    char path[300];
    snprintf(path, sizeof path, "%s/scratch.sqlite", dir);
    dct_evalstore_def d = dct_evalstore_def_default();
    d.durable = false; // the master's store is the one that must survive
    dct_evalstore *s = NULL;
    if (dct_evalstore_open(path, &d, &s, msg, msg_size) != DCT_OK) {
        rmdir(dir);
        return NULL;
    }
    return s;
}

static void remove_scratch(dct_evalstore *s, const char *dir)
{
    dct_evalstore_close(s);
    const char *names[3] = {"scratch.sqlite", "scratch.sqlite-wal", "scratch.sqlite-shm"};
    for (int i = 0; i < 3; ++i) {
        char path[300];
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        unlink(path);
    }
    rmdir(dir);
}

dct_status dct_calib_mpi_worker(const dct_calib_batch *b, dct_calib_task *tasks, size_t task_count, char *msg,
                                size_t msg_size)
{
    size_t *order = calloc(task_count ? task_count : 1, sizeof *order);
    size_t run_count = 0;
    char dir[256];
    dct_evalstore *scratch = order ? open_scratch(dir, msg, msg_size) : NULL;
    if (!order || !scratch || dct_calib_plan(b, tasks, task_count, order, &run_count) != DCT_OK) {
        if (!order) snprintf(msg, msg_size, "out of memory");
        free(order);
        if (scratch) remove_scratch(scratch, dir);
        MPI_Abort(MPI_COMM_WORLD, 1); // the master would wait for this rank forever
        return DCT_ERR_IO;
    }
    free(order);
    worker_state ws = {b->problem_key, {NULL, 0, 0, false}};
    dct_calib_batch wb = *b;
    wb.store = scratch;
    wb.progress = NULL;
    wb.interrupt = dct_interrupt_flag();
    for (;;) {
        MPI_Status probed;
        int flag = 0;
        MPI_Iprobe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &probed);
        if (!flag) {
            pause_briefly();
            continue;
        }
        int size = 0;
        unsigned char *data = receive(&probed, &size);
        if (probed.MPI_TAG == TAG_STOP) {
            free(data);
            break;
        }
        if (probed.MPI_TAG != TAG_TASK) { // a halt that came after its task ended
            free(data);
            continue;
        }
        size_t k = data ? take_task(data, (size_t)size, tasks, task_count, scratch, b->problem_key) : SIZE_MAX;
        free(data);
        if (k == SIZE_MAX) {
            fprintf(stderr, "dctcal calibrate: MPI rank: a task message from rank 0 could not be read\n");
            MPI_Abort(MPI_COMM_WORLD, 1);
        }
        dct_evalstore_set_put_hook(scratch, forward_record, &ws);
        bool store_failed = dct_calib_run_task(&wb, tasks, task_count, k, NULL, NULL) == DCT_ERR_IO;
        dct_wire_buffer done = {NULL, 0, 0, false};
        if (dct_wire_pack_u64(&done, k) != DCT_OK || dct_wire_pack_u64(&done, store_failed ? 1u : 0u) != DCT_OK ||
            dct_wire_pack_result(&done, &tasks[k]) != DCT_OK) {
            fprintf(stderr, "dctcal calibrate: MPI rank: out of memory for a result\n");
            MPI_Abort(MPI_COMM_WORLD, 1);
        }
        send_buffer(&done, 0, TAG_DONE);
        dct_wire_buffer_free(&done);
        dct_search_result_clear(&tasks[k].search);
    }
    dct_wire_buffer_free(&ws.out);
    remove_scratch(scratch, dir);
    return DCT_OK;
}

/* ---- the master ---- */

/// Rank 0's own search slot: one task at a time on a thread, so that 2 ranks make 2 workers
/// (the dispatching costs the master's main thread little: results/scaling.md).
typedef struct local_slot {
    pthread_t thread;
    pthread_mutex_t lock;
    pthread_cond_t wake;
    bool has_task, finished, quit;
    size_t k;
    bool store_failed;
    size_t evaluations; ///< guarded by lock: records this thread put into the store
} local_slot;

typedef struct master {
    const dct_calib_batch *b;
    dct_calib_task *tasks;
    size_t task_count, run_count;
    size_t *order;
    bool *dispatched;
    int ranks;
    long *busy;               ///< per rank: the task it runs, -1 idle
    double *t0;               ///< per rank: when its task was sent
    size_t *searches, *evals; ///< per rank
    double *busy_s;           ///< per rank
    size_t in_flight, runs_done, tasks_done, evaluations, reported;
    bool store_failed, halted;
    char store_msg[256];
    local_slot local;
    bool local_ok; ///< MPI gave FUNNELED: the master may run a thread of its own
} master;

static void *local_main(void *arg)
{
    master *m = arg;
    local_slot *ls = &m->local;
    pthread_mutex_lock(&ls->lock);
    for (;;) {
        while (!ls->has_task && !ls->quit) pthread_cond_wait(&ls->wake, &ls->lock);
        if (ls->quit) break;
        size_t k = ls->k;
        pthread_mutex_unlock(&ls->lock);
        bool failed = dct_calib_run_task(m->b, m->tasks, m->task_count, k, NULL, NULL) == DCT_ERR_IO;
        pthread_mutex_lock(&ls->lock);
        ls->store_failed = failed;
        ls->has_task = false;
        ls->finished = true;
    }
    pthread_mutex_unlock(&ls->lock);
    return NULL;
}

/// The master store's hook: counts the records the local thread writes (per-rank statistics).
static void count_local(void *user, const char *problem, const char *stage, const dct_eval *e)
{
    master *m = user;
    (void)problem;
    (void)stage;
    (void)e;
    if (pthread_equal(pthread_self(), m->local.thread)) {
        pthread_mutex_lock(&m->local.lock);
        ++m->local.evaluations;
        pthread_mutex_unlock(&m->local.lock);
    }
}

/// True when every warm-start source of task k is done.
static bool ready(const master *m, size_t k)
{
    const dct_calib_task *t = &m->tasks[k];
    for (unsigned i = 0; i < t->warm_from_count && i < DCT_CALIB_WARM_MAX; ++i) {
        if (t->warm_from[i] >= m->task_count || !m->tasks[t->warm_from[i]].done) return false;
    }
    return true;
}

/// The next task to start: the first ready one in longest-first order; -1 when none is.
static long next_ready(const master *m)
{
    for (size_t i = 0; i < m->run_count; ++i) {
        size_t k = m->order[i];
        if (!m->dispatched[k] && ready(m, k)) return (long)k;
    }
    return -1;
}

/// The stored records of task k (resume): its search's and its full-fidelity re-check's.
static dct_status pack_records(const master *m, size_t k, dct_wire_buffer *w)
{
    const dct_calib_batch *b = m->b;
    char labels[2][DCT_WIRE_LABEL_MAX];
    snprintf(labels[0], sizeof labels[0], "%s@%s", m->tasks[k].point.key, fidelity_name(b->fidelity));
    snprintf(labels[1], sizeof labels[1], "%s@full", m->tasks[k].point.key);
    int n_labels = b->fidelity == DCT_FIDELITY_FULL ? 1 : 2;
    dct_eval *recs[2] = {NULL, NULL};
    size_t counts[2] = {0, 0};
    dct_status st = DCT_OK;
    for (int i = 0; i < n_labels && b->resume && b->store && st == DCT_OK; ++i) {
        st = dct_evalstore_read_all(b->store, b->problem_key, labels[i], &recs[i], &counts[i]);
    }
    if (st == DCT_OK) st = dct_wire_pack_u64(w, counts[0] + counts[1]);
    for (int i = 0; i < 2 && st == DCT_OK; ++i) {
        for (size_t r = 0; r < counts[i] && st == DCT_OK; ++r) st = dct_wire_pack_eval(w, labels[i], &recs[i][r]);
    }
    free(recs[0]);
    free(recs[1]);
    return st;
}

/// Sends task k to a worker with its warm-start sources' results and its stored records.
static dct_status send_task(master *m, int rank, size_t k)
{
    const dct_calib_task *t = &m->tasks[k];
    dct_wire_buffer w = {NULL, 0, 0, false};
    dct_status st = dct_wire_pack_u64(&w, k);
    unsigned n_warm = t->warm_from_count < DCT_CALIB_WARM_MAX ? t->warm_from_count : DCT_CALIB_WARM_MAX;
    if (st == DCT_OK) st = dct_wire_pack_u64(&w, n_warm);
    for (unsigned i = 0; i < n_warm && st == DCT_OK; ++i) {
        st = dct_wire_pack_u64(&w, t->warm_from[i]);
        if (st == DCT_OK) st = dct_wire_pack_result(&w, &m->tasks[t->warm_from[i]]);
    }
    if (st == DCT_OK) st = pack_records(m, k, &w);
    if (st == DCT_OK) send_buffer(&w, rank, TAG_TASK);
    dct_wire_buffer_free(&w);
    return st;
}

/// Starts ready tasks on idle ranks (rank 0 = the local thread); false on a failure to send.
static bool dispatch(master *m, char *msg, size_t msg_size)
{
    for (int r = m->local_ok ? 0 : 1; r < m->ranks; ++r) {
        if (m->busy[r] >= 0) continue;
        long k = next_ready(m);
        if (k < 0) return true;
        if (r == 0) {
            pthread_mutex_lock(&m->local.lock);
            m->local.k = (size_t)k;
            m->local.has_task = true;
            pthread_cond_signal(&m->local.wake);
            pthread_mutex_unlock(&m->local.lock);
        } else if (send_task(m, r, (size_t)k) != DCT_OK) {
            snprintf(msg, msg_size, "cannot pack task %s for rank %d (out of memory or store read)",
                     m->tasks[k].point.label, r);
            return false;
        }
        m->dispatched[k] = true;
        m->busy[r] = k;
        m->t0[r] = dct_monotonic_s();
        ++m->in_flight;
    }
    return true;
}

/// Task k finished on rank r: its sharers get its result, the counters move on.
static void finish(master *m, int r, size_t k, bool store_failed)
{
    dct_calib_share_result(m->tasks, m->task_count, k);
    for (size_t j = 0; j < m->task_count; ++j) {
        if (j == k || m->tasks[j].same_as == (int)k) {
            m->tasks[j].done = true;
            ++m->tasks_done;
        }
    }
    if (store_failed && !m->store_failed) {
        m->store_failed = true;
        snprintf(m->store_msg, sizeof m->store_msg, "%s", m->tasks[k].message);
    }
    ++m->runs_done;
    --m->in_flight;
    ++m->searches[r];
    m->busy_s[r] += dct_monotonic_s() - m->t0[r];
    m->busy[r] = -1;
}

/// One evaluation record from a worker, into the one store.
static void store_record(master *m, int r, const unsigned char *d, size_t n)
{
    char label[DCT_WIRE_LABEL_MAX];
    dct_eval e;
    size_t used = 0;
    ++m->evals[r];
    ++m->evaluations;
    if (dct_wire_unpack_eval(d, n, label, sizeof label, &e, &used) != DCT_OK) {
        m->store_failed = true;
        snprintf(m->store_msg, sizeof m->store_msg, "an evaluation record from rank %d could not be read", r);
        return;
    }
    if (m->b->store && dct_evalstore_put(m->b->store, m->b->problem_key, label, &e) != DCT_OK && !m->store_failed) {
        char why[200];
        dct_evalstore_last_error(m->b->store, why, sizeof why);
        m->store_failed = true;
        snprintf(m->store_msg, sizeof m->store_msg, "cannot write the evaluation store, the run stops: %s", why);
    }
}

/// A result from worker r: false when it cannot be read (the job then aborts).
static bool take_result(master *m, int r, const unsigned char *d, size_t n)
{
    unsigned long long k = 0, failed = 0;
    size_t pos = 0, used = 0;
    if (dct_wire_unpack_u64(d, n, &k, &used) != DCT_OK || k >= m->task_count || m->busy[r] != (long)k) return false;
    pos += used;
    if (dct_wire_unpack_u64(d + pos, n - pos, &failed, &used) != DCT_OK) return false;
    pos += used;
    if (dct_wire_unpack_result(d + pos, n - pos, &m->tasks[k], &used) != DCT_OK) return false;
    finish(m, r, (size_t)k, failed != 0);
    return true;
}

/// Handles one message or the local thread's end; false when nothing happened.
static bool poll_once(master *m, bool *bad)
{
    if (m->local_ok && m->busy[0] >= 0) {
        pthread_mutex_lock(&m->local.lock);
        bool fin = m->local.finished;
        bool failed = m->local.store_failed;
        m->local.finished = false;
        pthread_mutex_unlock(&m->local.lock);
        if (fin) {
            finish(m, 0, (size_t)m->busy[0], failed);
            return true;
        }
    }
    MPI_Status probed;
    int flag = 0;
    MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &probed);
    if (!flag) return false;
    int size = 0;
    unsigned char *data = receive(&probed, &size);
    int r = probed.MPI_SOURCE;
    if (!data) {
        *bad = true;
    } else if (probed.MPI_TAG == TAG_EVAL) {
        store_record(m, r, data, (size_t)size);
    } else if (probed.MPI_TAG == TAG_DONE) {
        *bad = !take_result(m, r, data, (size_t)size);
    }
    free(data);
    return true;
}

/// Finished tasks in index order (as the thread batch), then the progress line.
static void report(master *m, double t0)
{
    const dct_calib_batch *b = m->b;
    if (!b->progress) return;
    dct_calib_progress pr;
    pthread_mutex_lock(&m->local.lock);
    pr.evaluations = m->evaluations + m->local.evaluations;
    pthread_mutex_unlock(&m->local.lock);
    pr.tasks_done = m->tasks_done;
    pr.task_count = m->task_count;
    pr.expected_evaluations = m->run_count * (b->problem->calibration.max_evaluations + 1u);
    pr.elapsed_s = dct_monotonic_s() - t0;
    while (m->reported < m->task_count && m->tasks[m->reported].done) {
        b->progress(b->progress_user, &pr, &m->tasks[m->reported]);
        ++m->reported;
    }
    b->progress(b->progress_user, &pr, NULL);
}

/// Stopping (interrupt or store failure): the running tasks stop at their next evaluation.
static void halt_workers(master *m)
{
    if (m->halted) return;
    m->halted = true;
    for (int r = 1; r < m->ranks; ++r) {
        if (m->busy[r] >= 0) MPI_Send(NULL, 0, MPI_BYTE, r, TAG_HALT, MPI_COMM_WORLD);
    }
}

/// The scheduling loop: until every search ran, or until the ones in flight after a stop.
static dct_status schedule(master *m, char *msg, size_t msg_size)
{
    const dct_calib_batch *b = m->b;
    double t0 = dct_monotonic_s(), last_report = 0.0;
    for (;;) {
        bool stopping = dct_interrupt_is_set(b->interrupt) || m->store_failed;
        if (stopping) {
            halt_workers(m);
        } else if (!dispatch(m, msg, msg_size)) {
            return DCT_ERR_NOMEM;
        }
        if (m->in_flight == 0 && (stopping || m->runs_done == m->run_count)) break;
        if (m->in_flight == 0) {
            snprintf(msg, msg_size, "no task is ready and none runs: the warm-start graph has a cycle");
            return DCT_ERR_VALUE;
        }
        bool bad = false;
        if (!poll_once(m, &bad)) pause_briefly();
        if (bad) {
            snprintf(msg, msg_size,
                     "a message from a worker rank could not be read (out of memory or a rank of "
                     "another build)");
            return DCT_ERR_VALUE;
        }
        if (dct_monotonic_s() - last_report >= 0.25) {
            report(m, t0);
            last_report = dct_monotonic_s();
        }
    }
    report(m, t0);
    return DCT_OK;
}

static void master_free(master *m)
{
    free(m->order);
    free(m->dispatched);
    free(m->busy);
    free(m->t0);
    free(m->searches);
    free(m->evals);
    free(m->busy_s);
}

/// The batch's status and message, as dct_calib_run_batch gives them.
static dct_status outcome(const master *m, char *msg, size_t msg_size)
{
    if (m->store_failed) {
        snprintf(msg, msg_size, "%s", m->store_msg);
        return DCT_ERR_IO;
    }
    if (dct_interrupt_is_set(m->b->interrupt)) {
        snprintf(msg, msg_size,
                 "interrupted: %zu of %zu points finished; every finished evaluation is stored, "
                 "run again with --resume",
                 m->tasks_done, m->task_count);
        return DCT_ERR_TIMEOUT;
    }
    for (size_t k = 0; k < m->task_count; ++k) {
        if (m->tasks[k].status != DCT_OK) {
            snprintf(msg, msg_size, "%s", m->tasks[k].message);
            return m->tasks[k].status;
        }
    }
    return DCT_OK;
}

dct_status dct_calib_run_batch_mpi(const dct_calib_batch *b, dct_calib_task *tasks, size_t task_count, FILE *log,
                                   char *msg, size_t msg_size)
{
    master m;
    memset(&m, 0, sizeof m);
    m.b = b;
    m.tasks = tasks;
    m.task_count = task_count;
    MPI_Comm_size(MPI_COMM_WORLD, &m.ranks);
    int provided = MPI_THREAD_SINGLE;
    MPI_Query_thread(&provided);
    m.local_ok = provided >= MPI_THREAD_FUNNELED;
    size_t n = task_count ? task_count : 1, nr = (size_t)m.ranks;
    m.order = calloc(n, sizeof *m.order);
    m.dispatched = calloc(n, sizeof *m.dispatched);
    m.busy = malloc(nr * sizeof *m.busy);
    m.t0 = calloc(nr, sizeof *m.t0);
    m.searches = calloc(nr, sizeof *m.searches);
    m.evals = calloc(nr, sizeof *m.evals);
    m.busy_s = calloc(nr, sizeof *m.busy_s);
    if (!m.order || !m.dispatched || !m.busy || !m.t0 || !m.searches || !m.evals || !m.busy_s ||
        dct_calib_plan(b, tasks, task_count, m.order, &m.run_count) != DCT_OK) {
        master_free(&m);
        snprintf(msg, msg_size, "out of memory for a batch of %zu points", task_count);
        MPI_Abort(MPI_COMM_WORLD, 1);
        return DCT_ERR_NOMEM;
    }
    for (size_t r = 0; r < nr; ++r) m.busy[r] = -1;
    pthread_mutex_init(&m.local.lock, NULL);
    pthread_cond_init(&m.local.wake, NULL);
    if (m.local_ok && pthread_create(&m.local.thread, NULL, local_main, &m) != 0) m.local_ok = false;
    if (b->store && m.local_ok) dct_evalstore_set_put_hook(b->store, count_local, &m);
    double wall0 = dct_monotonic_s();
    dct_status st = schedule(&m, msg, msg_size);
    if (st != DCT_OK) {
        // A broken schedule cannot be wound down message by message: stop every rank now.
        fprintf(stderr, "dctcal calibrate: %s\n", msg);
        MPI_Abort(MPI_COMM_WORLD, 1);
    }
    for (int r = 1; r < m.ranks; ++r) MPI_Send(NULL, 0, MPI_BYTE, r, TAG_STOP, MPI_COMM_WORLD);
    if (m.local_ok) {
        pthread_mutex_lock(&m.local.lock);
        m.local.quit = true;
        pthread_cond_signal(&m.local.wake);
        pthread_mutex_unlock(&m.local.lock);
        pthread_join(m.local.thread, NULL);
        m.evals[0] = m.local.evaluations;
    }
    if (b->store) dct_evalstore_set_put_hook(b->store, NULL, NULL);
    double wall = dct_monotonic_s() - wall0;
    for (int r = 0; log && r < m.ranks; ++r) {
        fprintf(log, "mpi: rank %d: %zu searches, %zu evaluations, %.2f s busy of %.2f s (%.0f%%)\n", r, m.searches[r],
                m.evals[r], m.busy_s[r], wall, wall > 0 ? 100.0 * m.busy_s[r] / wall : 0.0);
    }
    pthread_mutex_destroy(&m.local.lock);
    pthread_cond_destroy(&m.local.wake);
    st = outcome(&m, msg, msg_size);
    master_free(&m);
    return st;
}
