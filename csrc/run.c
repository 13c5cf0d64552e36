// The run loop: build the initial state, step the chosen engine from t_hat to the stop time,
// write frames on a log or linear schedule and report progress.
#include "run.h"

#include "build_id.h"

#include "cells.h"
#include "engine.h"
#include "flow.h"
#include "forces.h"
#include "checkpoint.h"
#include "init.h"
#include "output.h"
#include "particles.h"
#include "signals.h"
#include "stress.h"
#include "tasks.h"

#include <assert.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define RB_PROGRESS_INTERVAL_TTY 0.5  // seconds between progress redraws on a terminal
#define RB_PROGRESS_INTERVAL_LOG 30.0 // seconds between log lines otherwise
#define RB_ESCAPE_TOLERANCE 0.05	  // a disk edge beyond R_sys + this is an escape [d]

rbRunDef rb_run_default( void )
{
	rbRunDef def = {
		.params = NULL, .thread_count = 1, .quiet = false, .overwrite = false, .command_line = "", .input_path = NULL,
		.resume_path = NULL
	};
	return def;
}

static double rb_run_step_limit( const rbScheduleDef* def, const rbFlow* flow, double t )
{
	double speed = rb_flow_state( flow, t ).front_speed;
	return def->front_step > 0.0 && speed > 0.0 ? fmin( def->dt_max, def->front_step / speed ) : def->dt_max;
}

static double rb_run_frame_time( const rbScheduleDef* def, int k )
{
	if ( k == def->frame_count - 1 )
	{
		return def->t_end;
	}
	double fraction = (double)k / (double)( def->frame_count - 1 );
	return def->log_spacing ? def->t_start * pow( def->t_end / def->t_start, fraction )
							: def->t_start + fraction * ( def->t_end - def->t_start );
}

// In double: a step of 1e-300 tau makes a count no integer holds.
static double rb_run_interval_steps( const rbScheduleDef* def, const rbFlow* flow, int k )
{
	double t0 = rb_run_frame_time( def, k ), t1 = rb_run_frame_time( def, k + 1 );
	double steps = ceil( ( t1 - t0 ) / rb_run_step_limit( def, flow, t0 ) - 1e-9 );
	return steps < 1.0 ? 1.0 : steps;
}

double rb_run_schedule_steps( const rbScheduleDef* def, const rbFlow* flow )
{
	double step_count = 0.0;
	for ( int k = 0; k + 1 < def->frame_count; ++k )
	{
		step_count += rb_run_interval_steps( def, flow, k );
	}
	return step_count;
}

rbStatus rb_run_schedule_build( const rbScheduleDef* def, const rbFlow* flow, rbSchedule* schedule, rbError* error )
{
	assert( def->frame_count >= 2 && def->t_end > def->t_start && def->t_start > 0.0 && def->dt_max > 0.0 );
	assert( rb_run_schedule_steps( def, flow ) <= RB_SCHEDULE_STEPS_MAX );
	memset( schedule, 0, sizeof( *schedule ) );
	long long step_count = (long long)rb_run_schedule_steps( def, flow );
	schedule->step_count = step_count;
	schedule->frame_count = def->frame_count;
	schedule->times = malloc( (size_t)( step_count + 1 ) * sizeof( double ) );
	schedule->frame_steps = malloc( (size_t)def->frame_count * sizeof( long long ) );
	if ( schedule->times == NULL || schedule->frame_steps == NULL )
	{
		rb_run_schedule_destroy( schedule );
		return rb_error_set( error, RB_ERR_RUNTIME, "run: error: out of memory for a schedule of %lld steps",
							 step_count );
	}
	long long step = 0;
	for ( int k = 0; k + 1 < def->frame_count; ++k )
	{
		double t0 = rb_run_frame_time( def, k ), t1 = rb_run_frame_time( def, k + 1 );
		long long steps = (long long)rb_run_interval_steps( def, flow, k );
		schedule->frame_steps[k] = step;
		for ( long long n = 0; n < steps; ++n )
		{
			schedule->times[step + n] = t0 + ( t1 - t0 ) * (double)n / (double)steps;
		}
		step += steps;
	}
	assert( step == step_count );
	schedule->times[step_count] = def->t_end;
	schedule->frame_steps[def->frame_count - 1] = step_count;
	return RB_OK;
}

void rb_run_schedule_destroy( rbSchedule* schedule )
{
	free( schedule->times );
	free( schedule->frame_steps );
	memset( schedule, 0, sizeof( *schedule ) );
}

// The end of the run: the earlier of stop_time and the time R_s reaches the given fraction. In the
// equation-of-state run, instead of the front, the time the wall reaches R_end, where the disks'
// area (phi_init pi R_sys^2, as placed) fills eos.phi_end of pi R_end^2.
static double rb_run_end_time( const rbParams* params, const rbFlow* flow )
{
	double t_end = INFINITY;
	if ( params->stop_time > 0.0 )
	{
		t_end = params->stop_time;
	}
	if ( params->wall_speed > 0.0 )
	{
		double end_radius = params->radius * sqrt( params->phi_init / params->phi_end );
		return fmin( t_end, flow->t_start + ( params->radius - end_radius ) / params->wall_speed );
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
	double now = rb_engine_clock();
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
	// At least two digits: late in a large run the rate is a few steps a second.
	int decimals = rate < 10.0 ? 2 : ( rate < 100.0 ? 1 : 0 );
	fprintf( stderr, "%st = %.4g tau  R_s = %.4g d  step %lld/%lld  frame %d/%d  %.*f steps/s  %s %s%s",
			 progress->terminal ? "\r\033[K" : "raftbox: ", t, front, step, step_count, frame, frame_count, decimals, rate,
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

// Checks that the interrupted run's recorded schedule is the one recomputed from its config.
static rbStatus rb_run_check_resume( const rbCheckpoint* checkpoint, double t_start, double dt,
									 const rbSchedule* schedule, const char* path, rbError* error )
{
	long long frame = checkpoint->frame_count - 1;
	bool frame_known = frame < schedule->frame_count;
	long long step = frame_known ? schedule->frame_steps[frame] : -1;
	if ( checkpoint->t_start != t_start || checkpoint->dt != dt || checkpoint->step_count != schedule->step_count ||
		 frame_known == false || step != checkpoint->step || schedule->times[step] != checkpoint->time )
	{
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: --resume: the recorded schedule does not match its config (got t_start = "
							 "%.17g, dt = %.17g, %lld steps, frame %lld at step %lld; expected %.17g, %.17g, %lld, "
							 "step %lld)",
							 path, checkpoint->t_start, checkpoint->dt, checkpoint->step_count, frame,
							 checkpoint->step, t_start, dt, schedule->step_count, step );
	}
	return RB_OK;
}

// The output of a new run: an HDF5 name, not the input, a new file or a trajectory, in a folder
// that exists, and replaced only with --force and not while its writer runs. Checked before any
// set-up work and again just before the file is made; rb_output_create checks the last two once
// more as it names the file, and a file renamed over it meanwhile is found at close (output.h).
// WHERE is the key's place (run.ini:9, -o, --set), the path is what was got.
static rbStatus rb_run_check_output( const rbRunDef* def, bool before_set_up, rbError* error )
{
	const char* path = def->params->output;
	char where[RB_PATH_CAPACITY + 16];
	rb_params_where( def->params, "run.output", where, sizeof( where ) );
	const char* dot = strrchr( path, '.' );
	const char* slash = strrchr( path, '/' );
	if ( dot == NULL || ( slash != NULL && dot < slash ) ||
		 ( strcasecmp( dot, ".h5" ) != 0 && strcasecmp( dot, ".hdf5" ) != 0 && strcasecmp( dot, ".h5md" ) != 0 ) )
	{
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: run.output: not an HDF5 file name (got \"%s\", expected a name ending in "
							 ".h5, .hdf5 or .h5md)",
							 where, path );
	}
	struct stat output, input;
	bool exists = stat( path, &output ) == 0;
	if ( exists && def->input_path != NULL && stat( def->input_path, &input ) == 0 && input.st_dev == output.st_dev &&
		 input.st_ino == output.st_ino )
	{
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: run.output: it is the input %s (got \"%s\"; raftbox never writes over its "
							 "input, even with --force)",
							 where, def->input_path, path );
	}
	if ( exists && S_ISREG( output.st_mode ) == false )
	{
		// A FIFO would block the check below, and --force is for trajectories.
		return rb_error_set( error, RB_ERR_INPUT, "%s: error: run.output: not a regular file (got \"%s\", %s)", where,
							 path, S_ISDIR( output.st_mode ) ? "a directory" : "a FIFO, socket or device" );
	}
	if ( exists && def->overwrite == false )
	{
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: run.output: the file exists (got \"%s\"; use --force to replace it, or -o "
							 "another path)",
							 where, path );
	}
	if ( exists )
	{
		rbStatus status = rb_checkpoint_check_replace( path, error );
		if ( status != RB_OK )
		{
			rb_params_blame( def->params, "run.output", error );
		}
		return status;
	}
	if ( before_set_up )
	{
		char folder[RB_PATH_CAPACITY] = ".";
		if ( slash != NULL )
		{
			snprintf( folder, sizeof( folder ), "%.*s", slash == path ? 1 : (int)( slash - path ), path );
		}
		struct stat info;
		int cause = stat( folder, &info ) != 0			? errno
					: S_ISDIR( info.st_mode ) == false	? ENOTDIR
					: access( folder, W_OK | X_OK ) != 0 ? errno
														: 0;
		if ( cause != 0 )
		{
			return rb_error_set( error, RB_ERR_INPUT,
								 "%s: error: run.output: cannot create the file in %s (got \"%s\": %s)", where,
								 folder, path, strerror( cause ) );
		}
	}
	return RB_OK;
}

// One run in progress: what prepare, open, the step loop and finish hand on to each other.
typedef struct rbRun
{
	const rbRunDef* def;
	const rbParams* params;
	const rbEngineClass* engine_class;
	const char* path; // the output, or the run resumed
	bool resume;
	rbFlow flow;
	double t_start, t_end, dt; // [tau]
	char dt_note[256];		   // how the engine chose dt
	rbParticles state;
	rbCheckpoint checkpoint; // of the run resumed
	rbInitReport init_report;
	rbSchedule schedule;
	rbCells contact_cells;
	// run.stress: cells of side d_max + attraction range, the two virials of every disk
	rbCells stress_cells;
	rbVirial contact_virial;
	rbVirial attraction_virial;
	rbTaskPool* pool; // every parallel loop's threads, Box2D's included
	rbEngine* engine;
	rbOutput* output;
	rbProgress progress;
	int frame;			  // frames written
	long long first_step; // this process's first step
	long long step;		  // the current step
	double t;			  // [tau]
	double deepest;		  // deepest overlap over the frames [d]
	double step_seconds, frame_seconds;
} rbRun;

// The initial state (placed, or read back from the run resumed) and dt.
static rbStatus rb_run_prepare_state( rbRun* run, rbError* error )
{
	const rbParams* params = run->params;
	rbStatus status;
	if ( run->resume )
	{
		status = rb_output_resume( &run->output, run->path, RB_BUILD, RB_BUILD_KIND, &run->state, &run->checkpoint,
								   error );
		if ( status != RB_OK )
		{
			return status;
		}
		if ( run->def->quiet == false )
		{
			fprintf( stderr, "raftbox: resuming %s: %d particles from frame %lld (step %lld, t = %.4g tau)\n",
					 run->path, run->state.count, run->checkpoint.frame_count - 1, run->checkpoint.step,
					 run->checkpoint.time );
		}
	}
	else
	{
		rbInitDef init_def = rb_init_make( params );
		init_def.pool = run->pool;
		status = rb_init_build( &init_def, &run->state, &run->init_report, error );
		if ( status != RB_OK )
		{
			if ( status == RB_ERR_INPUT )
			{
				rb_params_blame( params, "system.phi_init", error );
			}
			return status;
		}
	}
	status = run->engine_class->choose_dt( params, &run->state, &run->dt, run->dt_note, sizeof( run->dt_note ),
										   error );
	if ( status == RB_ERR_INPUT )
	{
		rb_params_blame( params, "run.dt", error );
	}
	return status;
}

// The schedule of the run with steps of at most dt_max: more than RB_SCHEDULE_STEPS_MAX steps is
// bad input, blamed on what makes them many: a span that even steps of run.dt's largest value
// cannot cover (run.stop_time), run.dt, the reference engine's default step (set by the lightest
// disk's mass), or run.front_step.
static rbStatus rb_run_check_steps( const rbRun* run, double dt_max, rbScheduleDef* def, rbError* error )
{
	const rbParams* params = run->params;
	*def = ( rbScheduleDef ){
		.t_start = run->t_start,
		.t_end = run->t_end,
		.frame_count = params->frames,
		.log_spacing = strcmp( params->frame_spacing, "log" ) == 0,
		.dt_max = dt_max,
		.front_step = params->front_step,
	};
	double steps = rb_run_schedule_steps( def, &run->flow );
	if ( steps <= RB_SCHEDULE_STEPS_MAX )
	{
		return RB_OK;
	}
	rbScheduleDef plain = *def;
	plain.front_step = 0.0;
	rbScheduleDef longest = plain;
	longest.dt_max = 1.0;
	const char* key = rb_run_schedule_steps( &longest, &run->flow ) > RB_SCHEDULE_STEPS_MAX ? "run.stop_time"
					  : rb_run_schedule_steps( &plain, &run->flow ) <= RB_SCHEDULE_STEPS_MAX ? "run.front_step"
					  : params->dt > 0.0 || strcmp( params->engine, "reference" ) != 0		  ? "run.dt"
																							  : "system.mass";
	char limit[96] = "";
	if ( isfinite( dt_max ) )
	{
		snprintf( limit, sizeof( limit ), "dt = %g tau and ", dt_max );
	}
	size_t length = strlen( limit );
	snprintf( limit + length, sizeof( limit ) - length, "front_step = %g d", params->front_step );
	rb_error_set( error, RB_ERR_INPUT,
				  "parameters: error: %s: the run would take %.3g steps (got t = %g .. %g tau in steps of at most %s, "
				  "expected at most %.0e steps)",
				  key, steps, run->t_start, run->t_end, limit, RB_SCHEDULE_STEPS_MAX );
	rb_params_blame( params, key, error );
	return RB_ERR_INPUT;
}

// Prepare: the time span, the output checks, the initial state, dt and the schedule; all input
// errors are found here, before any file is written.
static rbStatus rb_run_prepare( rbRun* run, rbError* error )
{
	const rbParams* params = run->params;
	run->flow = rb_flow_make( params );
	run->t_start = rb_flow_time_at_radius( &run->flow, 1.0 );
	run->t_end = rb_run_end_time( params, &run->flow );
	if ( run->t_end <= run->t_start )
	{
		const char* key = run->t_end == params->stop_time ? "run.stop_time" : "run.stop_front_fraction";
		rb_error_set( error, RB_ERR_INPUT,
					  "parameters: error: %s: the run would end before it starts (got t_end = %g tau, R_s = %g d; "
					  "expected above t_hat = %g tau, where R_s = 1 d)",
					  key, run->t_end, rb_flow_front_radius( &run->flow, run->t_end ), run->t_start );
		rb_params_blame( params, key, error );
		return RB_ERR_INPUT;
	}
	rbStatus status = run->resume ? RB_OK : rb_run_check_output( run->def, true, error );
	// Before the set-up as far as it goes without the state: no engine steps longer than run.dt.
	rbScheduleDef schedule_def;
	if ( status == RB_OK )
	{
		status = rb_run_check_steps( run, params->dt > 0.0 ? params->dt : INFINITY, &schedule_def, error );
	}
	if ( status == RB_OK )
	{
		status = rb_run_prepare_state( run, error );
	}
	if ( status == RB_OK )
	{
		status = rb_run_check_steps( run, run->dt, &schedule_def, error );
	}
	if ( status == RB_OK )
	{
		status = rb_run_schedule_build( &schedule_def, &run->flow, &run->schedule, error );
	}
	if ( status == RB_OK && run->resume )
	{
		status = rb_run_check_resume( &run->checkpoint, run->t_start, run->dt, &run->schedule, run->path, error );
	}
	if ( status != RB_OK && run->output != NULL )
	{
		rbError ignored;
		rb_output_close( run->output, false, "interrupted", &ignored );
		run->output = NULL;
	}
	return status;
}

// Reported once the whole input is known to be good, so that bad input gets one line only.
static void rb_run_announce( const rbRun* run )
{
	if ( run->def->quiet )
	{
		return;
	}
	if ( run->resume == false )
	{
		fprintf( stderr, "raftbox: %d particles, phi = %.4f, relaxed in %d sweeps (deepest overlap %.1e d)\n",
				 run->state.count, run->init_report.phi, run->init_report.iterations, run->init_report.max_overlap );
	}
	fprintf( stderr, "raftbox: engine %s, %s, front advance <= %g d per step, t = %.4g .. %.4g tau in %lld steps, "
			 "%d frames -> %s\n",
			 run->engine_class->name, run->dt_note, run->params->front_step, run->t_start, run->t_end,
			 run->schedule.step_count, run->params->frames, run->path );
}

// The relaxation the paper's initial state gets before the front starts ("placing the particles
// randomly and then relaxing the system"): relax_time in equal steps of at most dt under
// rb_flow_at_rest, with the drag of the first step of the run, c(t_hat), so that the raft
// settles as it would at the start. The relaxed state replaces the initial one; its steps
// count as steps in the time split.
static rbStatus rb_run_relax( rbRun* run, rbError* error )
{
	const rbParams* params = run->params;
	double started = rb_engine_clock();
	long long count = (long long)ceil( params->relax_time / run->dt - 1e-9 );
	count = count < 1 ? 1 : count;
	double h = params->relax_time / (double)count;
	rbFlowState rest = rb_flow_at_rest( &run->flow, run->t_start );
	for ( long long n = 0; n < count; ++n )
	{
		if ( rb_signals_received() != 0 )
		{
			return rb_error_set( error, RB_INTERRUPTED, "run: interrupted by %s during the initial relaxation",
								 rb_signals_name( rb_signals_received() ) );
		}
		rbStatus status = run->engine_class->step( run->engine, &rest, run->t_start, h, error );
		if ( status != RB_OK )
		{
			return status;
		}
	}
	run->engine_class->read_state( run->engine, &run->state );
	run->step_seconds += rb_engine_clock() - started;
	if ( run->def->quiet == false )
	{
		fprintf( stderr, "raftbox: relaxed for %g tau with the attraction on, fluid at rest (%lld steps)\n",
				 params->relax_time, count );
	}
	return rb_run_check_state( params, &run->state, run->t_start, error );
}

// Open: the contact cells, the engine, the relaxation and (for a new run) the output file.
static rbStatus rb_run_open( rbRun* run, rbError* error )
{
	const rbParams* params = run->params;
	char engine_version[64], box2d_version[64];
	run->engine_class->describe( engine_version, sizeof( engine_version ) );
	rb_engine_find( "box2d" )->describe( box2d_version, sizeof( box2d_version ) );
	rbRunInfo info = {
		.raftbox_version = RB_VERSION,
		.raftbox_build = RB_BUILD,
		.raftbox_build_kind = RB_BUILD_KIND,
		.engine_version = engine_version,
		.box2d_version = box2d_version,
		.t_start = run->t_start,
		.t_end = run->t_end,
		.dt = run->dt,
		.step_count = run->schedule.step_count,
		.thread_count = run->def->thread_count,
		.command_line = run->def->command_line,
	};
	double max_diameter = 0.0;
	for ( int i = 0; i < run->state.count; ++i )
	{
		max_diameter = fmax( max_diameter, run->state.diameter[i] );
	}
	rbStatus status = rb_cells_create( &run->contact_cells, params->radius, max_diameter, run->state.count, error );
	if ( status == RB_OK && params->stress )
	{
		rbForceDef forces = rb_forces_make( params );
		status = rb_cells_create( &run->stress_cells, params->radius, rb_forces_cutoff( &forces, max_diameter ),
								  run->state.count, error );
		status = status == RB_OK ? rb_virial_create( &run->contact_virial, run->state.count, error ) : status;
		status = status == RB_OK ? rb_virial_create( &run->attraction_virial, run->state.count, error ) : status;
		if ( status == RB_OK && run->engine_class->contact_virial == NULL )
		{
			status = rb_error_set( error, RB_ERR_INPUT, "parameters: error: run.stress: engine %s cannot report its "
								   "contact forces (got run.stress = true)", run->engine_class->name );
			rb_params_blame( params, "run.stress", error );
		}
	}
	if ( status == RB_OK )
	{
		rbEngineDef engine_def = {
			.params = params,
			.initial = &run->state,
			.dt = run->dt,
			.thread_count = run->def->thread_count,
			.pool = run->pool,
		};
		status = run->engine_class->create( &engine_def, &run->engine, error );
	}
	if ( status == RB_OK && run->resume == false && params->relax_time > 0.0 )
	{
		status = rb_run_relax( run, error );
	}
	if ( status == RB_OK && run->resume == false )
	{
		status = rb_run_check_output( run->def, false, error );
	}
	if ( status == RB_OK && run->resume == false )
	{
		status = rb_output_create( &run->output, run->path, run->def->overwrite, params, &info, &run->state, error );
	}
	return status;
}

// Reads the engine's state at a frame step, checks it and appends it to the output.
static rbStatus rb_run_write_frame( rbRun* run, rbError* error )
{
	double frame_started = rb_engine_clock();
	run->engine_class->read_state( run->engine, &run->state );
	rbStatus status = rb_run_check_state( run->params, &run->state, run->t, error );
	if ( status != RB_OK )
	{
		return status;
	}
	rb_cells_build( &run->contact_cells, run->state.x, run->state.y, run->state.count );
	rbFlowState flow = rb_flow_state( &run->flow, run->t ); // the surfactant's, or the squeeze's
	rbObservables observables = {
		.front_radius = flow.front_radius,
		.drag_coefficient = flow.drag_coefficient,
		.max_overlap = rb_forces_max_overlap( &run->contact_cells, &run->state, run->pool ),
	};
	if ( run->params->stress )
	{
		// The contact forces the engine resolved (box2d: over its last step), the attraction at
		// the frame's positions (stress.h).
		status = run->engine_class->contact_virial( run->engine, &run->contact_virial, &observables.wall_force, error );
		if ( status != RB_OK )
		{
			return status;
		}
		rbForceDef forces = rb_forces_make( run->params );
		rb_cells_build( &run->stress_cells, run->state.x, run->state.y, run->state.count );
		rb_stress_attraction( &forces, &run->stress_cells, &run->state, &run->attraction_virial, run->pool );
		observables.contact_virial = &run->contact_virial;
		observables.attraction_virial = &run->attraction_virial;
	}
	run->deepest = fmax( run->deepest, observables.max_overlap );
	status = rb_output_write_frame( run->output, run->step, run->t, &run->state, &observables, error );
	run->frame += status == RB_OK;
	run->frame_seconds += rb_engine_clock() - frame_started;
	return status;
}

// The step loop: frames at their steps, a signal stops it between two steps.
static rbStatus rb_run_loop( rbRun* run, rbError* error )
{
	const rbSchedule* schedule = &run->schedule;
	long long step_count = schedule->step_count;
	run->progress = ( rbProgress ){
		.enabled = run->def->quiet == false,
		.terminal = isatty( STDERR_FILENO ) != 0,
		.started = rb_engine_clock(),
		.reported = rb_engine_clock(),
	};
	// A resumed run starts from its last complete frame, which is already written.
	run->frame = run->resume ? (int)run->checkpoint.frame_count : 0;
	run->first_step = run->resume ? run->checkpoint.step : 0;
	run->t = schedule->times[run->first_step];
	rbStatus status = RB_OK;
	for ( run->step = run->first_step; run->step <= step_count; ++run->step )
	{
		long long step = run->step;
		run->t = schedule->times[step];
		if ( run->frame < schedule->frame_count && step == schedule->frame_steps[run->frame] )
		{
			status = rb_run_write_frame( run, error );
			if ( status != RB_OK )
			{
				return status;
			}
		}
		if ( step < step_count && rb_signals_received() != 0 )
		{
			return rb_error_set( error, RB_INTERRUPTED, "run: interrupted by %s at t = %g tau (step %lld of %lld)",
								 rb_signals_name( rb_signals_received() ), run->t, step, step_count );
		}
		if ( step < step_count )
		{
			double step_started = rb_engine_clock();
			double h = schedule->times[step + 1] - run->t;
			// The explicit time dependence of the flow is taken at the middle of the step.
			rbFlowState flow = rb_flow_state( &run->flow, run->t + 0.5 * h );
			status = run->engine_class->step( run->engine, &flow, run->t, h, error );
			run->step_seconds += rb_engine_clock() - step_started;
		}
		rb_progress_report( &run->progress, run->t, rb_flow_front_radius( &run->flow, run->t ), step, step_count,
							run->frame, run->params->frames, false );
		if ( status != RB_OK )
		{
			++run->step;
			return status;
		}
	}
	return status;
}

// Closes the output with the run's outcome; a file replaced or removed meanwhile fails the run.
static rbStatus rb_run_close( rbRun* run, rbStatus status, rbError* error, bool* lost )
{
	char reason[sizeof( error->message ) + 32];
	if ( status == RB_OK )
	{
		snprintf( reason, sizeof( reason ), "completed" );
	}
	else if ( status == RB_INTERRUPTED )
	{
		snprintf( reason, sizeof( reason ), "interrupted by %s at step %lld", rb_signals_name( rb_signals_received() ),
				  run->step );
	}
	else
	{
		snprintf( reason, sizeof( reason ), "failed: %s", error->message );
	}
	// Whatever the run did, a file renamed over this one (another raftbox --force) or
	// removed has taken its frames: no success and no "frames kept" may be reported.
	*lost = rb_output_lost( run->output );
	rbError close_error;
	rbStatus close_status = rb_output_close( run->output, status == RB_OK, reason, &close_error );
	run->output = NULL;
	if ( *lost )
	{
		return rb_error_set( error, RB_ERR_RUNTIME,
							 "%s: error: run.output: the file was replaced or removed while this run wrote it (by "
							 "another raftbox --force?); its %d frames are lost",
							 run->path, run->frame );
	}
	if ( status == RB_OK && close_status != RB_OK )
	{
		*error = close_error;
		return close_status;
	}
	return status;
}

// Where the wall time of the steps and frames went, for the engines that time their contacts.
static void rb_run_time_split( const rbRun* run )
{
	if ( run->engine_class->contact_seconds != NULL && run->engine != NULL )
	{
		double contacts = run->engine_class->contact_seconds( run->engine );
		double model = run->step_seconds - contacts;
		fprintf( stderr,
				 "raftbox: time split: steps %.3g s = contact solver %.3g s + model forces, cells and wake "
				 "rules %.3g s (%.0f%% of the solver); frames %.3g s (%.0f%%)\n",
				 run->step_seconds, contacts, model, 100.0 * model / fmax( contacts, 1e-9 ), run->frame_seconds,
				 100.0 * run->frame_seconds / fmax( contacts, 1e-9 ) );
		if ( run->engine_class->describe_own_seconds != NULL )
		{
			char own[256];
			run->engine_class->describe_own_seconds( run->engine, own, sizeof( own ) );
			fprintf( stderr, "raftbox: model, cells and wake rules: %s\n", own );
		}
	}
}

static void rb_run_summary( const rbRun* run )
{
	long long step_count = run->schedule.step_count;
	double elapsed = rb_engine_clock() - run->progress.started;
	fprintf( stderr,
			 "raftbox: wrote %s: %d frames of %d particles, R_s = %.4g d at t = %.4g tau, deepest overlap "
			 "%.2e d, %.3g particle-steps/s\n",
			 run->path, run->frame, run->state.count, rb_flow_front_radius( &run->flow, run->t ), run->t, run->deepest,
			 (double)run->state.count * (double)( step_count - run->first_step ) / fmax( elapsed, 1e-9 ) );
	rb_run_time_split( run );
}

// Finish: the output closed with the outcome, the summary or what the file keeps.
static rbStatus rb_run_finish( rbRun* run, rbStatus status, rbError* error )
{
	bool lost = false;
	bool had_output = run->output != NULL;
	if ( had_output )
	{
		status = rb_run_close( run, status, error, &lost );
	}
	if ( status == RB_OK )
	{
		long long step_count = run->schedule.step_count;
		rb_progress_report( &run->progress, run->t, rb_flow_front_radius( &run->flow, run->t ), step_count, step_count,
							run->frame, run->params->frames, true );
		if ( run->def->quiet == false )
		{
			rb_run_summary( run );
		}
	}
	else if ( had_output && run->frame > 0 && lost == false )
	{
		// A stopped run is often a measurement cut short: its split covers the steps it made.
		if ( status == RB_INTERRUPTED && run->def->quiet == false )
		{
			rb_run_time_split( run );
		}
		// The frames written so far stay in the file: they show what went wrong, and an
		// interrupted run goes on from the last of them.
		size_t length = strlen( error->message );
		snprintf( error->message + length, sizeof( error->message ) - length, "; %d frames kept in %s%s%s",
				  run->frame, run->path, status == RB_INTERRUPTED ? "; continue with raftbox --resume " : "",
				  status == RB_INTERRUPTED ? run->path : "" );
	}
	return status;
}

rbStatus rb_run_execute( const rbRunDef* def, rbError* error )
{
	rbRun run = {
		.def = def,
		.params = def->params,
		.engine_class = rb_engine_find( def->params->engine ),
		.resume = def->resume_path != NULL,
		.path = def->resume_path != NULL ? def->resume_path : def->params->output,
	};
	assert( run.engine_class != NULL ); // rb_engine_check passed
	rb_signals_install();
	int threads = def->thread_count < RB_TASKS_WORKERS ? def->thread_count : RB_TASKS_WORKERS;
	rbStatus status = rb_tasks_create( &run.pool, threads, error );
	if ( status == RB_OK )
	{
		status = rb_run_prepare( &run, error );
	}
	if ( status != RB_OK )
	{
		rb_run_schedule_destroy( &run.schedule );
		rb_particles_destroy( &run.state );
		rb_tasks_destroy( run.pool );
		return status;
	}
	rb_run_announce( &run );
	status = rb_run_open( &run, error );
	if ( status == RB_OK )
	{
		status = rb_run_loop( &run, error );
	}
	status = rb_run_finish( &run, status, error );
	if ( run.engine != NULL )
	{
		run.engine_class->destroy( run.engine );
	}
	rb_cells_destroy( &run.contact_cells );
	rb_cells_destroy( &run.stress_cells );
	rb_virial_destroy( &run.contact_virial );
	rb_virial_destroy( &run.attraction_virial );
	rb_run_schedule_destroy( &run.schedule );
	rb_particles_destroy( &run.state );
	rb_tasks_destroy( run.pool );
	return status;
}
