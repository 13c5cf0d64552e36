// One simulation from parameters to trajectory: initial state, engine steps, frames, progress.
#pragma once

#include "flow.h"
#include "params.h"

#include <stdbool.h>

#define RB_VERSION "0.2.0"

typedef struct rbRunDef
{
	const rbParams* params; // validated
	int thread_count;
	bool quiet;				  // no progress on stderr
	bool overwrite;			  // replace an existing output file
	const char* command_line; // recorded in the output
	const char* input_path;	  // the RUN.ini read, never written over
	const char* resume_path;  // continue this interrupted run (params are its recorded config)
} rbRunDef;

rbRunDef rb_run_default( void );

// The time grid of a run. Frames fall at frame_count times from t_start to t_end, spaced evenly
// in t (linear) or in log t (log). Between two frames the steps are equal and no longer than
// dt(t) = min(dt_max, front_step / U(t)) at the first of the two frames, U the front speed
// (front_step = 0: dt_max). The front slows as t^(-1/4), so late steps are longer than early ones
// while the front, and the band it drives, advances at most front_step per step.
typedef struct rbSchedule
{
	long long step_count;
	double* times;			// step_count + 1 step times [tau]
	long long* frame_steps; // frame_count step indices, from 0 to step_count
	int frame_count;
} rbSchedule;

typedef struct rbScheduleDef
{
	double t_start, t_end; // [tau]
	int frame_count;
	bool log_spacing;
	double dt_max;	   // [tau]
	double front_step; // [d], 0 = off
} rbScheduleDef;

// The most steps a run may take (their times alone fill 0.8 GB).
#define RB_SCHEDULE_STEPS_MAX 1e8

// How many steps the schedule of def has, in double (a huge count stays finite and comparable).
double rb_run_schedule_steps( const rbScheduleDef* def, const rbFlow* flow );
// The schedule of def, which has at most RB_SCHEDULE_STEPS_MAX steps.
rbStatus rb_run_schedule_build( const rbScheduleDef* def, const rbFlow* flow, rbSchedule* schedule, rbError* error );
void rb_run_schedule_destroy( rbSchedule* schedule );

// Runs to the stop condition. SIGINT and SIGTERM stop it between steps with RB_INTERRUPTED and
// the frames written so far; the file records whether the run completed (output.h).
rbStatus rb_run_execute( const rbRunDef* def, rbError* error );
