// The H5MD 1.1 trajectory: positions, velocities, observables and the resolved parameters.
#pragma once

#include "params.h"
#include "particles.h"

#include <stdbool.h>

typedef struct rbOutput rbOutput;

// What the run was, beyond the parameters: recorded under /parameters.
typedef struct rbRunInfo
{
	const char* raftbox_version;
	const char* engine_version; // the running engine's library, e.g. "Box2D 3.1.1"
	const char* box2d_version;	// the Box2D linked into raftbox, whatever the engine
	double t_start;				// t_hat [tau]
	double t_end;				// [tau]
	double dt;					// [tau]
	long long step_count;
	int thread_count;
	const char* command_line;
} rbRunInfo;

// The observables written with every frame.
typedef struct rbObservables
{
	double front_radius;	 // R_s [d]
	double drag_coefficient; // c [k tau / d]
	double max_overlap;		 // deepest pair overlap [d]
} rbObservables;

// Creates (truncates) path and writes the static part: /h5md, the box, diameters, masses and
// /parameters. The caller has checked that overwriting is allowed.
rbStatus rb_output_create( rbOutput** output, const char* path, const rbParams* params, const rbRunInfo* info,
						   const rbParticles* particles, rbError* error );

// Appends one frame to every time series and flushes the file, so readers see it at once.
rbStatus rb_output_write_frame( rbOutput* output, long long step, double time, const rbParticles* particles,
								const rbObservables* observables, rbError* error );

// Closes the file; returns the status of the final flush.
rbStatus rb_output_close( rbOutput* output, rbError* error );
