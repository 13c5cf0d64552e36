// One simulation from parameters to trajectory: initial state, engine steps, frames, progress.
#pragma once

#include "params.h"

#include <stdbool.h>

#define RB_VERSION "0.1.0"

typedef struct rbRunDef
{
	const rbParams* params; // validated
	int thread_count;
	bool quiet;				  // no progress on stderr
	bool overwrite;			  // replace an existing output file
	const char* command_line; // recorded in the output
} rbRunDef;

rbRunDef rb_run_default( void );

// The frame steps for a run of step_count steps from t_start with step dt: frame_count strictly
// increasing step indices from 0 to step_count, spaced evenly in t (linear) or in log t (log).
// Returns RB_ERR_INPUT when there are more frames than steps.
rbStatus rb_run_frame_steps( double t_start, double dt, long long step_count, int frame_count, bool log_spacing,
							 long long* frame_steps, rbError* error );

rbStatus rb_run_execute( const rbRunDef* def, rbError* error );
