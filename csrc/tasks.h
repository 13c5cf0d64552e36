// raftbox's one thread pool: behind Box2D v3's task interface (b2EnqueueTaskCallback /
// b2FinishTaskCallback) and, through rb_tasks_parallel_for, for raftbox's own loops.
//
// Box2D's solver enqueues one single-item task per worker and only then waits on them; the
// tasks meet at barriers inside the solver. So enqueue must return at once and leave the work
// to other threads: a task run inline at enqueue would make the solver serial. The calling
// thread helps with any queued work while it waits in finish.
//
// Determinism. Box2D 3.1.1 picks the island to split from per-worker candidates and breaks
// ties by worker, so its result depends on how a task's items are cut into worker ranges. The
// pool therefore always cuts a task into the same blocks, at most RB_TASKS_WORKERS of them,
// and passes the block number as the worker index, whatever the number of threads that run
// them: a run is bitwise the same for any thread count.
#pragma once

#include "status.h"

#include <box2d/types.h>

// Box2D's workerCount; the most threads a run can use.
#define RB_TASKS_WORKERS 8

typedef struct rbTaskPool rbTaskPool;

// thread_count threads in all (1 to RB_TASKS_WORKERS), the calling thread included.
rbStatus rb_tasks_create( rbTaskPool** pool, int thread_count, rbError* error );
void rb_tasks_destroy( rbTaskPool* pool );

// Runs body over [0, count) cut into the blocks described above (at most RB_TASKS_WORKERS, of at
// least min_range items) and returns once all are done; block is the block number, so a result
// kept per block and combined in block order is the same for any thread count. pool NULL: the
// same blocks, one after the other, on the calling thread.
void rb_tasks_parallel_for( rbTaskPool* pool, int count, int min_range, b2TaskCallback* body, void* context );

// The b2WorldDef callbacks; the user context is the pool.
void* rb_tasks_enqueue( b2TaskCallback* task, int item_count, int min_range, void* task_context, void* pool );
void rb_tasks_finish( void* user_task, void* pool );
