// The checkpoint of a trajectory: where an interrupted run stands, continuing it (--resume), and
// whether a file may be replaced (--force).
#pragma once

#include "output.h"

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

// Reopens an interrupted run for writing: reads the checkpoint into state (created here, with
// diameters and masses), cuts every time series back to the complete frames and resumes SWMR
// writing; build and build_kind, the resuming raftbox's, are added to /parameters@raftbox_build and
// @raftbox_build_kind when they are not the last named there. RB_ERR_INPUT when the run completed
// or has no complete frame.
rbStatus rb_checkpoint_resume( rbOutput** output, const char* path, const char* build, const char* build_kind,
							   rbParticles* state, rbCheckpoint* checkpoint, rbError* error );
