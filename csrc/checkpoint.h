// The checkpoint of a trajectory (/checkpoint, docs/output-format.md#checkpoint): where an
// interrupted run stands, and what is asked of a file before a run writes it: whether it may be
// replaced (--force) and which run it holds (--resume). The writer (output.h) keeps the
// checkpoint with every frame and continues a run from it (rb_output_resume); this module knows
// the group's layout and opens no file for writing, so it depends on no writer.
#pragma once

#include "params.h"
#include "status.h"

// Where an interrupted run stands: its last complete frame and what /parameters says of it.
typedef struct rbCheckpoint
{
	long long frame_count; // complete frames; the state is that of frame frame_count - 1
	long long step;		   // step of that frame
	double time;		   // [tau]
	double t_start;		   // as recorded, to check against the recomputed schedule [tau]
	double dt;			   // [tau]
	long long step_count;
} rbCheckpoint;

// With --force: refuses (RB_ERR_INPUT) to replace path while the raftbox that writes it runs.
rbStatus rb_checkpoint_check_replace( const char* path, rbError* error );

// The resolved INI of the run recorded in path (/parameters@config); *config is malloc'ed.
// Fails with RB_ERR_INPUT when path is not a raftbox trajectory that can be resumed.
rbStatus rb_checkpoint_read_config( const char* path, char** config, rbError* error );

// That config loaded into params (over what params holds; not validated).
rbStatus rb_checkpoint_read_params( const char* path, rbParams* params, rbError* error );
