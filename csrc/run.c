// The run loop: build the initial state, step the chosen engine from t_hat to the stop time,
// write frames on a log or linear schedule and report progress.
#include "run.h"

#include "cells.h"
#include "engine.h"
#include "flow.h"
#include "forces.h"
#include "init.h"
#include "output.h"
#include "particles.h"

#include <assert.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define RB_PROGRESS_INTERVAL_TTY 0.5  // seconds between progress redraws on a terminal
#define RB_PROGRESS_INTERVAL_LOG 30.0 // seconds between log lines otherwise
#define RB_ESCAPE_TOLERANCE 0.05	  // a disk edge beyond R_sys + this is an escape [d]

rbRunDef rb_run_default( void )
{
	rbRunDef def = { .params = NULL, .thread_count = 1, .quiet = false, .overwrite = false, .command_line = "" };
	return def;
}

static double rb_run_clock( void )
{
	struct timespec now;
	clock_gettime( CLOCK_MONOTONIC, &now );
	return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

rbStatus rb_run_frame_steps( double t_start, double dt, long long step_count, int frame_count, bool log_spacing,
							 long long* frame_steps, rbError* error )
{
	assert( frame_count >= 2 && step_count >= 1 && t_start > 0.0 && dt > 0.0 );
	if ( (long long)frame_count > step_count + 1 )
	{
		return rb_error_set( error, RB_ERR_INPUT,
							 "parameters: error: run.frames: more frames than steps (got %d, expected at most %lld "
							 "for this dt and stop condition)",
							 frame_count, step_count + 1 );
	}
	double t_end = t_start + dt * (double)step_count;
	for ( int k = 0; k < frame_count; ++k )
	{
		double fraction = (double)k / (double)( frame_count - 1 );
		double t = log_spacing ? t_start * pow( t_end / t_start, fraction ) : t_start + fraction * ( t_end - t_start );
		frame_steps[k] = llround( ( t - t_start ) / dt );
	}
	// Early log frames can fall on the same step: push them apart, then pull back from the end.
	frame_steps[0] = 0;
	for ( int k = 1; k < frame_count; ++k )
	{
		if ( frame_steps[k] <= frame_steps[k - 1] )
		{
			frame_steps[k] = frame_steps[k - 1] + 1;
		}
	}
	frame_steps[frame_count - 1] = step_count;
	for ( int k = frame_count - 2; k >= 0; --k )
	{
		if ( frame_steps[k] >= frame_steps[k + 1] )
		{
			frame_steps[k] = frame_steps[k + 1] - 1;
		}
	}
	return RB_OK;
}

// The end of the run: the earlier of stop_time and the time R_s reaches the given fraction.
static double rb_run_end_time( const rbParams* params, const rbFlow* flow )
{
	double t_end = INFINITY;
	if ( params->stop_time > 0.0 )
	{
		t_end = params->stop_time;
	}
	if ( params->stop_front_fraction > 0.0 )
	{
		t_end = fmin( t_end, rb_flow_time_at_radius( flow, params->stop_front_fraction * params->radius ) );
	}
	return t_end;
}

static void rb_run_format_duration( double seconds, char* buffer, int capacity )
{
	if ( isfinite( seconds ) == false || seconds < 0.0 )
	{
		snprintf( buffer, capacity, "?" );
	}
	else if ( seconds < 60.0 )
	{
		snprintf( buffer, capacity, "%.0fs", seconds );
	}
	else if ( seconds < 3600.0 )
	{
		snprintf( buffer, capacity, "%dm%02ds", (int)( seconds / 60.0 ), (int)fmod( seconds, 60.0 ) );
	}
	else
	{
		snprintf( buffer, capacity, "%dh%02dm", (int)( seconds / 3600.0 ), (int)fmod( seconds / 60.0, 60.0 ) );
	}
}

typedef struct rbProgress
{
	bool enabled;
	bool terminal;
	double started;	 // wall clock [s]
	double reported; // wall clock of the last report [s]
	long long reported_step;
} rbProgress;

static void rb_progress_report( rbProgress* progress, double t, double front, long long step, long long step_count,
								int frame, int frame_count, bool final )
{
	if ( progress->enabled == false )
	{
		return;
	}
	double now = rb_run_clock();
	double interval = progress->terminal ? RB_PROGRESS_INTERVAL_TTY : RB_PROGRESS_INTERVAL_LOG;
	if ( final == false && now - progress->reported < interval )
	{
		return;
	}
	double elapsed = now - progress->started;
	// The recent rate: steps slow down as the band wakes more of the raft.
	double rate = final ? (double)step / fmax( elapsed, 1e-9 )
						: (double)( step - progress->reported_step ) / fmax( now - progress->reported, 1e-9 );
	progress->reported = now;
	progress->reported_step = step;
	char eta[32], spent[32];
	rb_run_format_duration( rate > 0.0 ? (double)( step_count - step ) / rate : NAN, eta, sizeof( eta ) );
	rb_run_format_duration( elapsed, spent, sizeof( spent ) );
	fprintf( stderr, "%st = %.4g tau  R_s = %.4g d  step %lld/%lld  frame %d/%d  %.0f steps/s  %s %s%s",
			 progress->terminal ? "\r\033[K" : "raftbox: ", t, front, step, step_count, frame, frame_count, rate,
			 final ? "elapsed" : "ETA", final ? spent : eta, progress->terminal && final == false ? "" : "\n" );
	fflush( stderr );
}

// A run that lost a particle through the wall or produced a non-finite position is broken.
static rbStatus rb_run_check_state( const rbParams* params, const rbParticles* state, double t, rbError* error )
{
	for ( int i = 0; i < state->count; ++i )
	{
		double r = hypot( state->x[i], state->y[i] );
		if ( isfinite( r ) == false || r + 0.5 * state->diameter[i] > params->radius + RB_ESCAPE_TOLERANCE )
		{
			return rb_error_set( error, RB_ERR_RUNTIME,
								 "run: error: particle %d left the domain at t = %g tau (got r = %g d, expected r + "
								 "d/2 <= R_sys = %g d); lower run.dt",
								 i, t, r, params->radius );
		}
	}
	return RB_OK;
}

rbStatus rb_run_execute( const rbRunDef* def, rbError* error )
{
	const rbParams* params = def->params;
	const rbEngineClass* engine_class = rb_engine_find( params->engine );
	assert( engine_class != NULL ); // rb_params_* checked the name
	rbFlow flow = rb_flow_make( params );
	double t_start = rb_flow_time_at_radius( &flow, 1.0 );
	double t_end = rb_run_end_time( params, &flow );
	if ( t_end <= t_start )
	{
		return rb_error_set( error, RB_ERR_INPUT,
							 "parameters: error: run.stop_time: the run would end before it starts (got t_end = %g "
							 "tau, expected above t_hat = %g tau)",
							 t_end, t_start );
	}
	if ( def->overwrite == false && access( params->output, F_OK ) == 0 )
	{
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: run.output: the file exists (use --force to replace it, or -o another path)",
							 params->output );
	}

	rbInitDef init_def = rb_init_make( params );
	rbParticles state;
	rbInitReport init_report;
	rbStatus status = rb_init_build( &init_def, &state, &init_report, error );
	if ( status != RB_OK )
	{
		return status;
	}
	if ( def->quiet == false )
	{
		fprintf( stderr, "raftbox: %d particles, phi = %.4f, relaxed in %d sweeps (deepest overlap %.1e d)\n",
				 state.count, init_report.phi, init_report.iterations, init_report.max_overlap );
	}

	double dt = 0.0;
	char note[256] = "";
	status = engine_class->choose_dt( params, &state, &dt, note, sizeof( note ), error );
	if ( status != RB_OK )
	{
		rb_particles_destroy( &state );
		return status;
	}
	long long step_count = (long long)ceil( ( t_end - t_start ) / dt - 1e-9 );
	step_count = step_count < 1 ? 1 : step_count;
	long long* frame_steps = malloc( (size_t)params->frames * sizeof( long long ) );
	if ( frame_steps == NULL )
	{
		rb_particles_destroy( &state );
		return rb_error_set( error, RB_ERR_RUNTIME, "run: error: out of memory" );
	}
	status = rb_run_frame_steps( t_start, dt, step_count, params->frames, strcmp( params->frame_spacing, "log" ) == 0,
								 frame_steps, error );
	if ( status != RB_OK )
	{
		free( frame_steps );
		rb_particles_destroy( &state );
		return status;
	}
	if ( def->quiet == false )
	{
		fprintf( stderr, "raftbox: engine %s, %s, t = %.4g .. %.4g tau in %lld steps, %d frames -> %s\n",
				 engine_class->name, note, t_start, t_start + dt * (double)step_count, step_count, params->frames,
				 params->output );
	}

	char engine_version[64], box2d_version[64];
	engine_class->describe( engine_version, sizeof( engine_version ) );
	rb_engine_find( "box2d" )->describe( box2d_version, sizeof( box2d_version ) );
	rbRunInfo info = {
		.raftbox_version = RB_VERSION,
		.engine_version = engine_version,
		.box2d_version = box2d_version,
		.t_start = t_start,
		.t_end = t_start + dt * (double)step_count,
		.dt = dt,
		.step_count = step_count,
		.thread_count = def->thread_count,
		.command_line = def->command_line,
	};

	double max_diameter = 0.0;
	for ( int i = 0; i < state.count; ++i )
	{
		max_diameter = fmax( max_diameter, state.diameter[i] );
	}
	rbCells contact_cells;
	rbEngine* engine = NULL;
	rbOutput* output = NULL;
	status = rb_cells_create( &contact_cells, params->radius, max_diameter, state.count, error );
	if ( status == RB_OK )
	{
		rbEngineDef engine_def = { .params = params, .initial = &state, .dt = dt, .thread_count = def->thread_count };
		status = engine_class->create( &engine_def, &engine, error );
	}
	if ( status == RB_OK )
	{
		status = rb_output_create( &output, params->output, params, &info, &state, error );
	}

	rbProgress progress = {
		.enabled = def->quiet == false,
		.terminal = isatty( STDERR_FILENO ) != 0,
		.started = rb_run_clock(),
		.reported = rb_run_clock(),
	};
	int frame = 0;
	double t = t_start;
	double deepest = 0.0;
	for ( long long step = 0; status == RB_OK && step <= step_count; ++step )
	{
		t = t_start + dt * (double)step;
		if ( step == frame_steps[frame] )
		{
			engine_class->read_state( engine, &state );
			status = rb_run_check_state( params, &state, t, error );
			if ( status != RB_OK )
			{
				break;
			}
			rb_cells_build( &contact_cells, state.x, state.y, state.count );
			rbObservables observables = {
				.front_radius = rb_flow_front_radius( &flow, t ),
				.drag_coefficient = rb_flow_drag_coefficient( &flow, t ),
				.max_overlap = rb_forces_max_overlap( &contact_cells, &state ),
			};
			deepest = fmax( deepest, observables.max_overlap );
			status = rb_output_write_frame( output, step, t, &state, &observables, error );
			frame += 1;
		}
		if ( status == RB_OK && step < step_count )
		{
			status = engine_class->step( engine, t, error );
		}
		rb_progress_report( &progress, t, rb_flow_front_radius( &flow, t ), step, step_count, frame, params->frames,
							false );
	}

	if ( output != NULL )
	{
		rbError close_error;
		rbStatus close_status = rb_output_close( output, &close_error );
		if ( status == RB_OK && close_status != RB_OK )
		{
			status = close_status;
			*error = close_error;
		}
	}
	if ( status == RB_OK )
	{
		rb_progress_report( &progress, t, rb_flow_front_radius( &flow, t ), step_count, step_count, frame,
							params->frames, true );
		if ( def->quiet == false )
		{
			double elapsed = rb_run_clock() - progress.started;
			fprintf( stderr,
					 "raftbox: wrote %s: %d frames of %d particles, R_s = %.4g d at t = %.4g tau, deepest overlap "
					 "%.2e d, %.3g particle-steps/s\n",
					 params->output, frame, state.count, rb_flow_front_radius( &flow, t ), t, deepest,
					 (double)state.count * (double)step_count / fmax( elapsed, 1e-9 ) );
		}
	}
	else if ( output != NULL && frame > 0 )
	{
		// The frames written so far stay in the file: they show what went wrong.
		size_t length = strlen( error->message );
		snprintf( error->message + length, sizeof( error->message ) - length, "; %d frames kept in %s", frame,
				  params->output );
	}
	if ( engine != NULL )
	{
		engine_class->destroy( engine );
	}
	rb_cells_destroy( &contact_cells );
	free( frame_steps );
	rb_particles_destroy( &state );
	return status;
}
