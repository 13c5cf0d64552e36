// The reference engine: the authors' hard-particle model without a physics library. Disks are
// stiff linear springs with normal damping, integrated by symplectic Euler with implicit drag.
//
// Contact. A pair i, j with centre distance r below s = (d_i + d_j)/2 overlaps by delta = s - r.
// With n = (x_j - x_i)/r and the normal relative speed v_n = (v_j - v_i).n (> 0: separating),
// the force on i is -f n (and +f n on j), with the linear spring-dashpot
//   f = k_n delta - gamma m_red v_n,     m_red = m_i m_j / (m_i + m_j),
// k_n = reference.stiffness, gamma = reference.damping. The dashpot is the plain linear one
// (not clipped to repulsion): the relative motion during a contact is then the damped oscillator
// delta'' + gamma delta' + omega0^2 delta = 0, omega0 = sqrt(k_n / m_red), which gives, for a
// contact that lasts half a damped period, the closed-form contact time and restitution
//   t_c = pi / omega_d,  omega_d = sqrt(omega0^2 - gamma^2 / 4),  e = exp(-gamma t_c / 2)
// (k_n = 5000 k/d, gamma = 40 / tau, m = 1: e = 0.53). The price of the linear dashpot is a
// brief pull, at most gamma m_red v_n, at the end of a separating contact; clipping f at zero
// would remove it but lose the closed form. Disks are frictionless.
// The wall at R_sys is the same spring-dashpot against a flat wall (infinite mass, so m_red =
// m_i) acting on the overlap r_i + d_i/2 - R_sys along the radial direction.
//
// Step. With F the contact force at (x, v) plus the shared attraction at x, the fluid velocity u
// and drag coefficient c of the step's flow (the run takes it at the step's midpoint time),
//   v' = (v + h (F + c u) / m) / (1 + h c / m)   (rb_forces_drag_update: backward-Euler drag)
//   x' = x + h v'
// Every particle sums its own pairs in cell order and writes into a second buffer, so the step is
// the same for any thread count. run.substep is Box2D's and is ignored here.
//
// Time step. The pair contact period is T_c = 2 pi sqrt(m_red / k_n) for the lightest pair; the
// default is T_c / 20 (0.0025 tau for quick.ini), or 3/4 of the bound below when that is
// smaller. A user dt is refused above the stability limit of symplectic Euler for the stiffest
// mode any contact network of these disks can have: for
// a linear mode of rate lambda (omega^2) and damping rate Gamma, symplectic Euler is stable
// while h^2 lambda + 2 h Gamma < 4, i.e. h < 4 / (Gamma + sqrt(Gamma^2 + 4 lambda)). Gershgorin
// row sums of the mass-weighted stiffness and damping matrices bound lambda and Gamma: disk i
// touches at most K_i = floor(pi / asin(d_min / (d_i + d_min))) disks (6 for equal sizes) and
// the wall, so
//   lambda <= max_i k_n [K_i (1/m_i + 1/sqrt(m_i m_min)) + 1/m_i],
//   Gamma  <= max_i gamma [K_i f_i + 1],  f_i = max over m_j of (m_j + sqrt(m_i m_j)) / (m_i + m_j).
// For equal disks of mass m this is lambda <= 13 k_n / m against 2 k_n / m for an isolated pair
// and 6 k_n / m for a close-packed triangular lattice (whose measured limit, 0.0082 tau for
// k_n = 5000, gamma = 40, m = 1, is where the formula puts it: tests/c/test_engine_reference.c).
#include "engine.h"

#include "cells.h"
#include "flow.h"
#include "forces.h"

#include <assert.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define RB_REFERENCE_STEPS_PER_PERIOD 20.0 // default dt = T_c / 20: about ten steps per contact
#define RB_REFERENCE_LIMIT_FRACTION 0.75	// and never above 3/4 of the stability bound
#define RB_REFERENCE_SORT_INTERVAL 200		// steps between re-sorts of the storage by cell
#define RB_REFERENCE_MIN_RANGE 64			// fewest disks per block of the contact loop

struct rbEngine
{
	rbForceDef forces;
	double dt;		  // [tau]
	double radius;	  // wall radius R_sys [d]
	double wall_radius; // the wall the next step presses with: R_sys, or the equation-of-state run's R_w [d]
	double wall_speed;	// and its inward speed [d / tau]
	double stiffness; // k_n [k / d]
	double damping;	  // gamma [1 / tau]
	rbTaskPool* pool; // the run's threads, or NULL

	// The storage is kept sorted by cell, so that the disks a cell search visits lie close in
	// memory; order maps it back to the caller's indices.
	rbParticles state; // x, y, vx, vy at the current time; diameter and mass
	rbParticles next;  // x, y, vx, vy being written by a step, swapped in after it
	int* order;		   // order[k]: the caller's index of the disk stored at k
	int* scratch_index;
	double* scratch;
	rbCells cells;
	long long step_count; // steps taken, for the sort schedule
};

static void rb_reference_describe( char* buffer, int capacity )
{
	snprintf( buffer, capacity, "raftbox spring-dashpot (no library)" );
}

typedef struct rbReferenceLimits
{
	double mass_min;		 // lightest disk [k tau^2 / d]
	double reduced_mass_min; // lightest pair, or the lightest disk against the wall when alone [k tau^2 / d]
	double period;			 // T_c = 2 pi sqrt(m_red / k_n) [tau]
	double dt_max;			 // symplectic Euler stability bound over every contact network [tau]
} rbReferenceLimits;

static rbReferenceLimits rb_reference_limits( const rbParams* params, const rbParticles* particles )
{
	assert( particles->count >= 1 && params->stiffness > 0.0 );
	double k = params->stiffness;
	double gamma = params->damping;
	double m1 = INFINITY, m2 = INFINITY, m_max = 0.0, d_min = INFINITY;
	for ( int i = 0; i < particles->count; ++i )
	{
		double m = particles->mass[i];
		if ( m < m1 )
		{
			m2 = m1;
			m1 = m;
		}
		else if ( m < m2 )
		{
			m2 = m;
		}
		m_max = fmax( m_max, m );
		d_min = fmin( d_min, particles->diameter[i] );
	}
	rbReferenceLimits limits;
	limits.mass_min = m1;
	limits.reduced_mass_min = isfinite( m2 ) ? m1 * m2 / ( m1 + m2 ) : m1;
	limits.period = 2.0 * M_PI * sqrt( limits.reduced_mass_min / k );

	double lambda = 0.0, Gamma = 0.0;
	for ( int i = 0; i < particles->count; ++i )
	{
		double m = particles->mass[i];
		// The 1e-9 keeps the exact six of equal disks from rounding down to five.
		int kissing = (int)floor( M_PI / asin( d_min / ( particles->diameter[i] + d_min ) ) + 1e-9 );
		lambda = fmax( lambda, k * ( kissing * ( 1.0 / m + 1.0 / sqrt( m * m1 ) ) + 1.0 / m ) );
		// (s^2 + s) / (1 + s^2), s = sqrt(m_j / m_i), grows up to s = 1 + sqrt(2).
		double s = fmin( sqrt( m_max / m ), 1.0 + M_SQRT2 );
		double f = ( s * s + s ) / ( 1.0 + s * s );
		Gamma = fmax( Gamma, gamma * ( kissing * f + 1.0 ) );
	}
	limits.dt_max = 4.0 / ( Gamma + sqrt( Gamma * Gamma + 4.0 * lambda ) );
	return limits;
}

static rbStatus rb_reference_choose_dt( const rbParams* params, const rbParticles* initial, double* dt, char* note,
										int note_capacity, rbError* error )
{
	rbReferenceLimits limits = rb_reference_limits( params, initial );
	if ( params->dt > 0.0 )
	{
		if ( params->dt > limits.dt_max )
		{
			return rb_error_set( error, RB_ERR_INPUT,
								 "parameters: error: run.dt: unstable for the reference engine's contacts with "
								 "reference.stiffness = %g k/d, reference.damping = %g /tau and the lightest disk of "
								 "mass %.4g (got %g, expected at most %.4g)",
								 params->stiffness, params->damping, limits.mass_min, params->dt, limits.dt_max );
		}
		*dt = params->dt;
		snprintf( note, note_capacity, "dt = %g tau (run.dt; stable up to %.3g tau)", *dt, limits.dt_max );
	}
	else
	{
		*dt = limits.period / RB_REFERENCE_STEPS_PER_PERIOD;
		const char* rule = "T_c / 20";
		// Only a damping far above critical, or wildly unequal disks, make the bound the tighter rule.
		if ( *dt > RB_REFERENCE_LIMIT_FRACTION * limits.dt_max )
		{
			*dt = RB_REFERENCE_LIMIT_FRACTION * limits.dt_max;
			rule = "3/4 of the stability limit";
		}
		snprintf( note, note_capacity, "dt = %.4g tau = %s, contact period T_c = 2 pi sqrt(m_red/k_n) = %.4g tau "
				  "(reference default; stable up to %.3g tau)", *dt, rule, limits.period, limits.dt_max );
	}
	if ( params->friction != 0.0 )
	{
		size_t length = strlen( note );
		snprintf( note + length, (size_t)note_capacity > length ? (size_t)note_capacity - length : 0,
				  "; frictionless: forces.friction ignored" );
	}
	return RB_OK;
}

static void rb_reference_destroy( rbEngine* engine )
{
	if ( engine == NULL )
	{
		return;
	}
	free( engine->order );
	free( engine->scratch_index );
	free( engine->scratch );
	rb_cells_destroy( &engine->cells );
	rb_particles_destroy( &engine->state );
	rb_particles_destroy( &engine->next );
	free( engine );
}

static rbStatus rb_reference_create( const rbEngineDef* def, rbEngine** out, rbError* error )
{
	const rbParticles* initial = def->initial;
	int count = initial->count;
	assert( def->dt > 0.0 );
	rbEngine* engine = calloc( 1, sizeof( rbEngine ) );
	if ( engine == NULL )
	{
		return rb_error_set( error, RB_ERR_RUNTIME, "engine reference: error: out of memory" );
	}
	engine->forces = rb_forces_make( def->params );
	engine->dt = def->dt;
	engine->radius = def->params->radius;
	engine->wall_radius = engine->radius;
	engine->stiffness = def->params->stiffness;
	engine->damping = def->params->damping;
	engine->pool = def->pool;

	rbStatus status = rb_particles_create( &engine->state, count, error );
	if ( status == RB_OK )
	{
		status = rb_particles_create( &engine->next, count, error );
	}
	if ( status != RB_OK )
	{
		rb_reference_destroy( engine );
		return status;
	}
	size_t capacity = count > 0 ? (size_t)count : 1;
	engine->order = malloc( capacity * sizeof( int ) );
	engine->scratch_index = malloc( capacity * sizeof( int ) );
	engine->scratch = malloc( capacity * sizeof( double ) );
	if ( engine->order == NULL || engine->scratch_index == NULL || engine->scratch == NULL )
	{
		rb_reference_destroy( engine );
		return rb_error_set( error, RB_ERR_RUNTIME, "engine reference: error: out of memory for %d particles", count );
	}
	double max_diameter = 0.0;
	for ( int i = 0; i < count; ++i )
	{
		engine->state.x[i] = initial->x[i];
		engine->state.y[i] = initial->y[i];
		engine->state.vx[i] = initial->vx[i];
		engine->state.vy[i] = initial->vy[i];
		engine->state.diameter[i] = engine->next.diameter[i] = initial->diameter[i];
		engine->state.mass[i] = engine->next.mass[i] = initial->mass[i];
		engine->order[i] = i;
		max_diameter = fmax( max_diameter, initial->diameter[i] );
	}
	// One grid serves both: the cell side d_max + range covers contacts (r < d_max) and attraction.
	status = rb_cells_create( &engine->cells, engine->radius, rb_forces_cutoff( &engine->forces, max_diameter ), count,
							  error );
	if ( status != RB_OK )
	{
		rb_reference_destroy( engine );
		return status;
	}
	*out = engine;
	return RB_OK;
}

// Reorders the storage as the freshly built cell list orders the disks, then rebuilds it.
static void rb_reference_sort( rbEngine* engine )
{
	int count = engine->state.count;
	const int* by_cell = engine->cells.cell_particle;
	double* arrays[] = { engine->state.x,  engine->state.y,		   engine->state.vx,
						 engine->state.vy, engine->state.diameter, engine->state.mass };
	for ( size_t a = 0; a < sizeof( arrays ) / sizeof( arrays[0] ); ++a )
	{
		for ( int k = 0; k < count; ++k )
		{
			engine->scratch[k] = arrays[a][by_cell[k]];
		}
		memcpy( arrays[a], engine->scratch, (size_t)count * sizeof( double ) );
	}
	for ( int k = 0; k < count; ++k )
	{
		engine->scratch_index[k] = engine->order[by_cell[k]];
	}
	memcpy( engine->order, engine->scratch_index, (size_t)count * sizeof( int ) );
	rb_cells_build( &engine->cells, engine->state.x, engine->state.y, count );
}

// The repulsion f of a pair overlapping by delta, v_n = (v_j - v_i).n (> 0: separating): the
// spring-dashpot of the header, f = k_n delta - gamma m_red v_n; the force on i is -f n.
static inline double rb_reference_contact_force( double k, double gamma, double overlap, double normal_speed,
												 double mass_i, double mass_j )
{
	double reduced_mass = mass_i * mass_j / ( mass_i + mass_j );
	return k * overlap - gamma * reduced_mass * normal_speed;
}

// The wall's push f on a disk overlapping it by delta, moving outward at v_r: -f e_r on the disk.
static inline double rb_reference_wall_force( double k, double gamma, double overlap, double radial_speed,
											  double mass )
{
	return k * overlap + gamma * mass * radial_speed;
}

// What one block of the contact loop needs, and the first non-finite particle it found.
typedef struct rbReferenceTask
{
	const rbEngine* engine;
	rbParticles* next;
	rbFlowState flow;
	double h;		 // [tau]
	int first_bad[RB_TASKS_WORKERS]; // per block; count when none
} rbReferenceTask;

// The hot loop: attraction, contacts, wall and drag for particles [start, end). Kept whole: it
// is one pass over each particle's pairs in cell order (the attraction and the contacts share
// the candidates, so they are visited once), and cut further it would read less clearly.
static void rb_reference_block( int start_item, int end_item, uint32_t block, void* context )
{
	rbReferenceTask* task = context;
	const rbEngine* engine = task->engine;
	const rbForceDef* forces = &engine->forces;
	const rbCells* cells = &engine->cells;
	const double* x = engine->state.x;
	const double* y = engine->state.y;
	const double* vx = engine->state.vx;
	const double* vy = engine->state.vy;
	const double* diameter = engine->state.diameter;
	const double* mass = engine->state.mass;
	double k = engine->stiffness, gamma = engine->damping, radius = engine->radius;
	// The equation-of-state run's wall at R_w (the middle of the step), moving inward: its dashpot
	// takes the disk's speed relative to it.
	double wall_speed = 0.0;
	if ( task->flow.wall_radius > 0.0 )
	{
		radius = fmin( radius, task->flow.wall_radius );
		wall_speed = task->flow.wall_speed;
	}
	double h = task->h;
	int first_bad = engine->state.count;
	for ( int i = start_item; i < end_item; ++i )
	{
		double xi = x[i], yi = y[i], vxi = vx[i], vyi = vy[i], mi = mass[i];
		double force_x = 0.0, force_y = 0.0;
		// Same pairs, in the same order, as rb_cells_gather visits.
		int start[3], end[3];
		int rows = rb_cells_block( cells, cells->particle_cell[i], start, end );
		for ( int row = 0; row < rows; ++row )
		{
			for ( int slot = start[row]; slot < end[row]; ++slot )
			{
				int j = cells->cell_particle[slot];
				double dx = x[j] - xi, dy = y[j] - yi;
				double contact = 0.5 * ( diameter[i] + diameter[j] );
				double r2 = dx * dx + dy * dy;
				// Most candidates are out of range: skip their square root. The margin leaves the
				// decision to the exact gap test of rb_forces_attraction_at, as in forces.c.
				double reach = contact + forces->range;
				if ( r2 > reach * reach * ( 1.0 + 1e-9 ) || j == i || r2 == 0.0 )
				{
					continue;
				}
				double r = sqrt( r2 );
				double nx = dx / r, ny = dy / r;
				double f = -rb_forces_attraction_at( forces, r - contact );
				if ( r < contact )
				{
					double normal_speed = ( vx[j] - vxi ) * nx + ( vy[j] - vyi ) * ny;
					double reduced_mass = mi * mass[j] / ( mi + mass[j] );
					// The spring-dashpot of rb_reference_contact_force, summed term by term into f
					// as it always was (the same bits for a seed).
					f += k * ( contact - r ) - gamma * reduced_mass * normal_speed;
				}
				force_x -= f * nx;
				force_y -= f * ny;
			}
		}
		double ri = sqrt( xi * xi + yi * yi );
		double wall_overlap = ri + 0.5 * diameter[i] - radius;
		if ( wall_overlap > 0.0 && ri > 0.0 )
		{
			double nx = xi / ri, ny = yi / ri;
			double radial_speed = vxi * nx + vyi * ny;
			if ( wall_speed != 0.0 )
			{
				radial_speed += wall_speed;
			}
			double f = rb_reference_wall_force( k, gamma, wall_overlap, radial_speed, mi );
			force_x -= f * nx;
			force_y -= f * ny;
		}
		double ux, uy;
		rb_flow_velocity( &task->flow, xi, yi, &ux, &uy );
		double drag = rb_flow_drag_at( &task->flow, xi, yi );
		double vx_new = rb_forces_drag_update( vxi, force_x, ux, drag, mi, h );
		double vy_new = rb_forces_drag_update( vyi, force_y, uy, drag, mi, h );
		task->next->vx[i] = vx_new;
		task->next->vy[i] = vy_new;
		task->next->x[i] = xi + h * vx_new;
		task->next->y[i] = yi + h * vy_new;
		if ( isfinite( task->next->x[i] ) == false || isfinite( task->next->y[i] ) == false )
		{
			first_bad = i < first_bad ? i : first_bad;
		}
	}
	task->first_bad[block] = first_bad;
}

static rbStatus rb_reference_step( rbEngine* engine, const rbFlowState* flow, double t, double h, rbError* error )
{
	assert( 0.0 < h && h <= engine->dt * ( 1.0 + 1e-12 ) );
	int count = engine->state.count;
	rbReferenceTask task = { .engine = engine, .next = &engine->next, .flow = *flow, .h = h };
	// The wall the next step presses with (its middle, a step of h on): the contact virial of the
	// state is that step's forces, as for the springs between disks.
	engine->wall_radius = flow->wall_radius > 0.0 ? fmin( engine->radius, flow->wall_radius - h * flow->wall_speed )
											  : engine->radius;
	engine->wall_speed = flow->wall_radius > 0.0 ? flow->wall_speed : 0.0;
	for ( int b = 0; b < RB_TASKS_WORKERS; ++b )
	{
		task.first_bad[b] = count;
	}

	rb_cells_build( &engine->cells, engine->state.x, engine->state.y, count );
	if ( engine->step_count % RB_REFERENCE_SORT_INTERVAL == 0 )
	{
		rb_reference_sort( engine );
	}
	engine->step_count += 1;
	rb_tasks_parallel_for( engine->pool, count, RB_REFERENCE_MIN_RANGE, rb_reference_block, &task );
	int first_bad = count;
	for ( int b = 0; b < RB_TASKS_WORKERS; ++b )
	{
		first_bad = task.first_bad[b] < first_bad ? task.first_bad[b] : first_bad;
	}
	if ( first_bad < count )
	{
		return rb_error_set( error, RB_ERR_RUNTIME,
							 "engine reference: error: particle %d: position not finite at t = %g (the contacts "
							 "diverged; lower run.dt)",
							 engine->order[first_bad], t + h );
	}

	// Swap the current and next position and velocity arrays.
	double** current[] = { &engine->state.x, &engine->state.y, &engine->state.vx, &engine->state.vy };
	double** written[] = { &engine->next.x, &engine->next.y, &engine->next.vx, &engine->next.vy };
	for ( int a = 0; a < 4; ++a )
	{
		double* swap = *current[a];
		*current[a] = *written[a];
		*written[a] = swap;
	}
	return RB_OK;
}

static void rb_reference_read_state( rbEngine* engine, rbParticles* state )
{
	assert( state->count == engine->state.count );
	for ( int k = 0; k < state->count; ++k )
	{
		int i = engine->order[k];
		state->x[i] = engine->state.x[k];
		state->y[i] = engine->state.y[k];
		state->vx[i] = engine->state.vx[k];
		state->vy[i] = engine->state.vy[k];
	}
}

// The contact virial at the current state (stress.h): the same springs and dashpots the next step
// applies. A pair overlapping by delta pushes i by -f n, n = (x_j - x_i)/r, and r_ij = -r n, so
// (1/2) r_ij (x) f_ij = (1/2) f r n (x) n; the wall pushes by -f e_r at the branch
// b = (R_sys - r_i) e_r, which adds -b (x) (-f e_r) = f (R_sys - r_i) e_r (x) e_r.
static rbStatus rb_reference_contact_virial( rbEngine* engine, rbVirial* virial, double* wall_force, rbError* error )
{
	int count = engine->state.count;
	(void)error; // nothing to fail
	assert( virial->count == count );
	const double* x = engine->state.x;
	const double* y = engine->state.y;
	const double* vx = engine->state.vx;
	const double* vy = engine->state.vy;
	const double* diameter = engine->state.diameter;
	const double* mass = engine->state.mass;
	double k = engine->stiffness, gamma = engine->damping, radius = engine->wall_radius;
	const rbCells* cells = &engine->cells;
	rb_cells_build( &engine->cells, x, y, count );
	rb_virial_clear( virial );
	double wall = 0.0;
	for ( int i = 0; i < count; ++i )
	{
		int out = engine->order[i]; // the caller's index
		int start[3], end[3];
		int rows = rb_cells_block( cells, cells->particle_cell[i], start, end );
		for ( int row = 0; row < rows; ++row )
		{
			for ( int slot = start[row]; slot < end[row]; ++slot )
			{
				int j = cells->cell_particle[slot];
				double dx = x[j] - x[i], dy = y[j] - y[i];
				double contact = 0.5 * ( diameter[i] + diameter[j] );
				double r2 = dx * dx + dy * dy;
				if ( j == i || r2 == 0.0 || r2 >= contact * contact )
				{
					continue;
				}
				double r = sqrt( r2 );
				double nx = dx / r, ny = dy / r;
				double normal_speed = ( vx[j] - vx[i] ) * nx + ( vy[j] - vy[i] ) * ny;
				double f = rb_reference_contact_force( k, gamma, contact - r, normal_speed, mass[i], mass[j] );
				rb_virial_add( virial, out, 0.5 * f * r, nx, ny, nx, ny );
			}
		}
		double ri = sqrt( x[i] * x[i] + y[i] * y[i] );
		double wall_overlap = ri + 0.5 * diameter[i] - radius;
		if ( wall_overlap > 0.0 && ri > 0.0 )
		{
			double nx = x[i] / ri, ny = y[i] / ri;
			double f = rb_reference_wall_force( k, gamma, wall_overlap, vx[i] * nx + vy[i] * ny + engine->wall_speed,
												mass[i] );
			rb_virial_add( virial, out, f * ( radius - ri ), nx, ny, nx, ny );
			wall += f;
		}
	}
	*wall_force = wall;
	return RB_OK;
}

const rbEngineClass rb_engine_reference = {
	.name = "reference",
	.describe = rb_reference_describe,
	.choose_dt = rb_reference_choose_dt,
	.create = rb_reference_create,
	.step = rb_reference_step,
	.read_state = rb_reference_read_state,
	.destroy = rb_reference_destroy,
	.contact_virial = rb_reference_contact_virial,
};
