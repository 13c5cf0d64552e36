// The H5MD 1.1 trajectory: positions, velocities, observables, the resolved parameters and the
// checkpoint that lets an interrupted run continue.
//
// Crash safety. The file is written in HDF5's single-writer/multiple-reader (SWMR) mode: HDF5
// then orders its metadata writes so that the file on disk is a valid HDF5 file at every
// moment, so a process killed at any instant (SIGKILL, a crash) leaves a file
// that opens. Readers open it with SWMR read access (h5py: File(path, "r", swmr=True)) while
// it is being written or after a crash; once closed it is an ordinary HDF5 file. Each frame is
// appended, flushed, and only then counted in /checkpoint@frames_complete (flushed again), so
// the first frames_complete frames of every time series are complete whatever the moment of
// the kill; readers use that prefix. The file is created under a unique temporary name and named
// PATH once its layout is written and SWMR has started, so PATH never names a half-made file.
#pragma once

#include "checkpoint.h"
#include "params.h"
#include "particles.h"
#include "stress.h"

#include <stdbool.h>

typedef struct rbOutput rbOutput;

// What the run was, beyond the parameters: recorded under /parameters.
typedef struct rbRunInfo
{
	const char* raftbox_version;
	const char* raftbox_build;	// the commit it was built from, e.g. "fe64a0d7c2b1" or "...-dirty"
	const char* raftbox_build_kind; // "checkout" (make) or "wheel" (pip)
	const char* engine_version; // the running engine's library, e.g. "Box2D 3.1.1"
	const char* box2d_version;	// the Box2D linked into raftbox, whatever the engine
	double t_start;				// t_hat [tau]
	double t_end;				// [tau]
	double dt;					// [tau]
	long long step_count;
	int thread_count;
	const char* command_line;
} rbRunInfo;

// The observables written with every frame (each one a series of output.c's table).
typedef struct rbObservables
{
	double front_radius;	 // R_s [d]
	double drag_coefficient; // c [k tau / d]
	double max_overlap;		 // deepest pair overlap [d]
	// run.stress (NULL otherwise): each disk's virial of its contact forces and of its attraction
	// (stress.h) [k d], and the total normal force on the wall [k].
	const rbVirial* contact_virial;
	const rbVirial* attraction_virial;
	double wall_force;
} rbObservables;

// Creates path and writes the static part: /h5md, the box, diameters, masses, /parameters and
// /checkpoint with completed = 0 and stop_reason = "running". The file is made as
// PATH.XXXXXX.part (a random name, created exclusively: no link is followed) and named path once
// its layout is written and SWMR has started. An existing path is replaced only with replace
// and only if no live raftbox writes it; a path made meanwhile by another run, without replace,
// or a file in use is RB_ERR_INPUT, and this run's file is removed.
rbStatus rb_output_create( rbOutput** output, const char* path, bool replace, const rbParams* params,
						   const rbRunInfo* info, const rbParticles* particles, rbError* error );

// Appends one frame to every time series, stores the full state (float64 positions and
// velocities, angles, flags) as the checkpoint, flushes and counts the frame as complete.
rbStatus rb_output_write_frame( rbOutput* output, long long step, double time, const rbParticles* particles,
								const rbObservables* observables, rbError* error );

// Reopens an interrupted run for writing: reads the checkpoint into state (created here, with
// diameters and masses), cuts every time series back to the complete frames and resumes SWMR
// writing; build and build_kind, the resuming raftbox's, are added to /parameters@raftbox_build and
// @raftbox_build_kind when they are not the last named there. RB_ERR_INPUT when the run completed
// or has no complete frame.
rbStatus rb_output_resume( rbOutput** output, const char* path, const char* build, const char* build_kind,
						   rbParticles* state, rbCheckpoint* checkpoint, rbError* error );

// Whether the path no longer names the file written: another process renamed a file over it or
// removed it, and the frames written went with the file this writer still holds open.
bool rb_output_lost( const rbOutput* output );

// Records whether the run completed and why it stopped (e.g. "completed", "interrupted by
// SIGINT", "failed: ...") and closes the file; returns the status of the final writes.
rbStatus rb_output_close( rbOutput* output, bool completed, const char* stop_reason, rbError* error );
