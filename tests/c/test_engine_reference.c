// Unit tests of the reference engine (engine_reference.c) against closed-form results: static
// overlaps, restitution and contact time of the linear spring-dashpot, the implicit drag, the
// time-step rule and its stability bound, and determinism across thread counts.
#include "cells.h"
#include "engine.h"
#include "flow.h"
#include "forces.h"
#include "init.h"
#include "params.h"
#include "particles.h"


#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

// phi_rcp this small makes c(t) = sqrt(phi_rcp / (phi_init t)) about 1e-15: no drag.
#define NO_DRAG_PHI_RCP 1.0e-30

static const rbEngineClass* reference( void )
{
	const rbEngineClass* engine_class = rb_engine_find( "reference" );
	assert_non_null( engine_class );
	return engine_class;
}

static rbParams test_params( void )
{
	rbParams params = rb_params_default();
	snprintf( params.engine, sizeof( params.engine ), "reference" );
	params.radius = 10.0;
	params.phi_rcp = NO_DRAG_PHI_RCP;
	return params;
}

static rbEngine* create( const rbParams* params, const rbParticles* particles, double dt, rbTaskPool* pool )
{
	rbEngineDef def = { .params = params, .initial = particles, .dt = dt, .thread_count = 1, .pool = pool };
	rbEngine* engine = NULL;
	rbError error;
	assert_int_equal( reference()->create( &def, &engine, &error ), RB_OK );
	return engine;
}

// One step from t to t + dt under the model's flow at the midpoint, as the run takes it.
static rbStatus step( rbEngine* engine, const rbParams* params, double t, double dt, rbError* error )
{
	rbFlow flow = rb_flow_make( params );
	rbFlowState state = rb_flow_state( &flow, t + 0.5 * dt );
	return reference()->step( engine, &state, t, dt, error );
}

// Unit disks along x at the given centres and velocities.
static void make_row( rbParticles* particles, int count, const double* x, const double* vx, const double* mass )
{
	assert_int_equal( rb_particles_create( particles, count, NULL ), RB_OK );
	for ( int i = 0; i < count; ++i )
	{
		particles->x[i] = x[i];
		particles->vx[i] = vx[i];
		particles->diameter[i] = 1.0;
		particles->mass[i] = mass[i];
	}
}

// The damped linear oscillator of a contact: delta'' + gamma delta' + (k / m_red) delta = 0
// lasts t_c = pi / omega_d and returns a fraction e = exp(-gamma t_c / 2) of the normal speed.
static double damped_frequency( double k, double gamma, double reduced_mass )
{
	return sqrt( k / reduced_mass - 0.25 * gamma * gamma );
}

static double restitution( double k, double gamma, double reduced_mass )
{
	return exp( -0.5 * gamma * M_PI / damped_frequency( k, gamma, reduced_mass ) );
}

static void registered_without_a_library( void** state )
{
	(void)state;
	char description[128];
	reference()->describe( description, sizeof( description ) );
	assert_string_equal( description, "raftbox spring-dashpot (no library)" );
	assert_non_null( strstr( rb_engine_names(), "reference" ) );
}

static void unknown_engine_names_where_and_lists_the_registered_ones( void** state )
{
	(void)state;
	rbError error;
	assert_int_equal( rb_engine_check( "reference", "run.ini:2", &error ), RB_OK );
	assert_int_equal( rb_engine_check( "lammps", "run.ini:2", &error ), RB_ERR_INPUT );
	assert_string_equal( error.message,
						 "run.ini:2: error: run.engine: unknown engine (got \"lammps\", expected one of box2d|reference)" );
}

// Two touching disks attract with the constant force A (contact is within the range) and the
// spring pushes back with k delta: at rest delta = A / k, whatever the masses.
static void attracting_pair_settles_at_force_over_stiffness( void** state )
{
	(void)state;
	const double cases[][2] = { { 1.0, 5000.0 }, { 3.0, 2000.0 }, { 0.5, 20000.0 } }; // A [k], k_n [k/d]
	for ( int c = 0; c < 3; ++c )
	{
		rbParams params = test_params();
		params.attraction = cases[c][0];
		params.stiffness = cases[c][1];
		double x[2] = { -0.5, 0.5 }, v[2] = { 0.0, 0.0 }, m[2] = { 1.0, 0.7 };
		rbParticles particles;
		make_row( &particles, 2, x, v, m );
		double dt;
		char note[256];
		rbError error;
		assert_int_equal( reference()->choose_dt( &params, &particles, &dt, note, sizeof( note ), &error ), RB_OK );
		rbEngine* engine = create( &params, &particles, dt, NULL );
		// The dashpot damps the contact at gamma / 2 = 20 / tau: 5 tau leaves e^-100 of the motion.
		for ( int n = 0; n * dt < 5.0; ++n )
		{
			assert_int_equal( step( engine, &params, 1.0, dt, &error ), RB_OK );
		}
		reference()->read_state( engine, &particles );
		double overlap = 1.0 - ( particles.x[1] - particles.x[0] );
		assert_float_equal( overlap, cases[c][0] / cases[c][1], 1e-9 );
		assert_float_equal( particles.vx[0], 0.0, 1e-9 );
		assert_float_equal( particles.vx[1], 0.0, 1e-9 );
		reference()->destroy( engine );
		rb_particles_destroy( &particles );
	}
}

// A head-on collision without attraction or drag: momentum is conserved exactly, the relative
// speed comes back multiplied by e and the disks touch for t_c.
static void head_on_collision_has_the_dashpot_restitution( void** state )
{
	(void)state;
	const double dampings[] = { 0.0, 40.0, 80.0 };
	for ( int c = 0; c < 3; ++c )
	{
		rbParams params = test_params();
		params.attraction = 0.0;
		params.damping = dampings[c];
		double x[2] = { -0.6, 0.6 }, v[2] = { 0.5, -1.0 }, m[2] = { 1.0, 0.5 };
		rbParticles particles;
		make_row( &particles, 2, x, v, m );
		double reduced_mass = 1.0 / 3.0;
		double dt = 1.0e-5; // omega0 dt = 1.2e-3: the discrete restitution is within 1e-3
		rbEngine* engine = create( &params, &particles, dt, NULL );
		rbError error;
		int contact_steps = 0;
		for ( int n = 0; n < 60000; ++n )
		{
			assert_int_equal( step( engine, &params, 1.0, dt, &error ), RB_OK );
			reference()->read_state( engine, &particles );
			contact_steps += particles.x[1] - particles.x[0] < 1.0;
		}
		// 0.2 d at relative speed 1.5 closes in 0.13 tau; the run is 0.6 tau: they have parted.
		assert_true( particles.x[1] - particles.x[0] > 1.0 + 0.1 );
		double momentum = m[0] * particles.vx[0] + m[1] * particles.vx[1];
		assert_float_equal( momentum, m[0] * v[0] + m[1] * v[1], 1e-12 );
		double e = ( particles.vx[1] - particles.vx[0] ) / ( v[0] - v[1] );
		double expected = restitution( params.stiffness, dampings[c], reduced_mass );
		assert_float_equal( e, expected, 2e-3 );
		double contact_time = M_PI / damped_frequency( params.stiffness, dampings[c], reduced_mass );
		assert_float_equal( contact_steps * dt, contact_time, 3.0 * dt );
		reference()->destroy( engine );
		rb_particles_destroy( &particles );
	}
}

// The wall is the same spring-dashpot with m_red = m: e = exp(-gamma pi / (2 sqrt(k/m - gamma^2/4))).
static void wall_bounce_has_the_dashpot_restitution( void** state )
{
	(void)state;
	rbParams params = test_params();
	params.radius = 10.0;
	params.attraction = 0.0;
	double x[1] = { 9.0 }, v[1] = { 1.0 }, m[1] = { 1.0 };
	rbParticles particles;
	make_row( &particles, 1, x, v, m );
	double dt = 1.0e-5;
	rbEngine* engine = create( &params, &particles, dt, NULL );
	rbError error;
	double deepest = 0.0;
	for ( int n = 0; n < 150000; ++n )
	{
		assert_int_equal( step( engine, &params, 1.0, dt, &error ), RB_OK );
		reference()->read_state( engine, &particles );
		deepest = fmax( deepest, particles.x[0] + 0.5 - params.radius );
	}
	assert_true( particles.x[0] + 0.5 < params.radius - 0.1 ); // on its way back in
	assert_float_equal( -particles.vx[0], restitution( params.stiffness, params.damping, 1.0 ), 2e-3 );
	// The undamped bound on the deepest overlap: v sqrt(m / k).
	assert_true( deepest > 0.0 && deepest < 1.0 * sqrt( 1.0 / params.stiffness ) );
	assert_float_equal( particles.y[0], 0.0, 0.0 );
	reference()->destroy( engine );
	rb_particles_destroy( &particles );
}

// The closed forms of docs/model.md at time t: c = sqrt(phi_rcp / (phi_init t)), U = (3/4) R_s / t,
// R_s = K sqrt(dgamma) t^(3/4) (mu rho = 1).
static double model_drag( const rbParams* params, double t )
{
	return sqrt( params->phi_rcp / ( params->phi_init * t ) );
}

static double model_front_speed( const rbParams* params, double t )
{
	return 0.75 * params->K * sqrt( params->dgamma ) * pow( t, 0.75 ) / t;
}

// Apart by a gap g, a pair at rest is pulled together by the law's force F(g) (constant A, or
// harmonic 2 A (1 - g / range)) and by nothing beyond the range: one step from rest gives
// v = h F / m toward the partner, whatever the masses (no drag, no contact).
static void separated_pair_feels_the_attraction_law_within_its_range( void** state )
{
	(void)state;
	const char* laws[] = { "constant", "harmonic" };
	const double fractions[] = { 0.3, 0.9, 1.01 }; // g / range
	for ( int l = 0; l < 2; ++l )
	{
		for ( int g = 0; g < 3; ++g )
		{
			rbParams params = test_params();
			snprintf( params.attraction_law, sizeof( params.attraction_law ), "%s", laws[l] );
			double gap = fractions[g] * params.attraction_range;
			double x[2] = { -0.5 - 0.5 * gap, 0.5 + 0.5 * gap }, v[2] = { 0.0, 0.0 }, m[2] = { 1.0, 0.7 };
			rbParticles particles;
			make_row( &particles, 2, x, v, m );
			double dt = 0.0025;
			rbEngine* engine = create( &params, &particles, dt, NULL );
			rbError error;
			assert_int_equal( step( engine, &params, 1.0, dt, &error ), RB_OK );
			reference()->read_state( engine, &particles );
			double force = fractions[g] >= 1.0 ? 0.0
						   : l == 0	   ? params.attraction
										   : 2.0 * params.attraction * ( 1.0 - fractions[g] );
			assert_float_equal( particles.vx[0], dt * force / m[0], 1e-12 );
			assert_float_equal( particles.vx[1], -dt * force / m[1], 1e-12 );
			reference()->destroy( engine );
			rb_particles_destroy( &particles );
		}
	}
}

// A light disk inside the front follows the backward-Euler relaxation onto the fluid velocity,
// v_n = U (1 - (1 + h c / m)^-n), even for h c / m > 1 where explicit drag would oscillate.
static void free_disk_relaxes_onto_the_fluid_implicitly( void** state )
{
	(void)state;
	rbParams params = test_params();
	params.phi_rcp = 0.84;
	double x[1] = { 3.0 }, v[1] = { 0.0 }, m[1] = { 1.0e-3 };
	rbParticles particles;
	make_row( &particles, 1, x, v, m );
	double dt = 0.0025, t = 10.0; // R_s(10) = 9.2 d: the disk stays inside the front
	rbEngine* engine = create( &params, &particles, dt, NULL );
	double c = model_drag( &params, t + 0.5 * dt ), U = model_front_speed( &params, t + 0.5 * dt );
	assert_true( dt * c / m[0] > 1.0 );
	rbError error;
	for ( int n = 1; n <= 200; ++n )
	{
		assert_int_equal( step( engine, &params, t, dt, &error ), RB_OK );
		reference()->read_state( engine, &particles );
		double expected = U * ( 1.0 - pow( 1.0 + dt * c / m[0], -n ) );
		assert_float_equal( particles.vx[0], expected, 1e-12 );
	}
	assert_float_equal( particles.vy[0], 0.0, 0.0 );
	reference()->destroy( engine );
	rb_particles_destroy( &particles );
}

// Ahead of the front the fluid is at rest: a disk moving there slows as (1 + h c / m)^-n under
// surfactant.drag_region = everywhere and keeps its speed under front (nothing else acts on it).
static void drag_region_front_leaves_disks_ahead_undamped( void** state )
{
	(void)state;
	const char* regions[] = { "everywhere", "front" };
	for ( int r = 0; r < 2; ++r )
	{
		rbParams params = test_params();
		params.radius = 20.0;
		params.phi_rcp = 0.84;
		snprintf( params.drag_region, sizeof( params.drag_region ), "%s", regions[r] );
		double x[1] = { 10.0 }, v[1] = { 0.3 }, m[1] = { 1.0 };
		rbParticles particles;
		make_row( &particles, 1, x, v, m );
		double dt = 0.0025, t = 1.0; // R_s(1) = 1.6 d: the disk stays far ahead of the front
		rbEngine* engine = create( &params, &particles, dt, NULL );
		rbError error;
		for ( int n = 0; n < 400; ++n )
		{
			assert_int_equal( step( engine, &params, t, dt, &error ), RB_OK );
		}
		reference()->read_state( engine, &particles );
		double c = model_drag( &params, t + 0.5 * dt );
		double expected = r == 0 ? 0.3 * pow( 1.0 + dt * c / m[0], -400 ) : 0.3;
		assert_true( r == 1 || expected < 0.3 * 0.25 ); // the drag would have slowed it fourfold
		assert_float_equal( particles.vx[0], expected, 1e-12 );
		reference()->destroy( engine );
		rb_particles_destroy( &particles );
	}
}

// A disk that the fluid drives into the wall rests where the spring balances the drag: k delta = c U.
static void flow_presses_a_disk_into_the_wall( void** state )
{
	(void)state;
	rbParams params = test_params();
	params.radius = 10.0;
	params.phi_rcp = 0.84;
	params.attraction = 0.0;
	double x[1] = { 9.5 }, v[1] = { 0.0 }, m[1] = { 1.0 };
	rbParticles particles;
	make_row( &particles, 1, x, v, m );
	double dt = 0.0025, t = 20.0; // R_s(20) = 15.4 d > R_sys: the fluid moves at the wall
	rbEngine* engine = create( &params, &particles, dt, NULL );
	rbError error;
	for ( int n = 0; n < 10000; ++n ) // 25 tau, six relaxation times m / c of the drag
	{
		assert_int_equal( step( engine, &params, t, dt, &error ), RB_OK );
	}
	reference()->read_state( engine, &particles );
	double c = model_drag( &params, t + 0.5 * dt ), U = model_front_speed( &params, t + 0.5 * dt );
	double overlap = particles.x[0] + 0.5 - params.radius;
	assert_float_equal( overlap, c * U / params.stiffness, 1e-3 * c * U / params.stiffness );
	assert_float_equal( particles.vx[0], 0.0, 1e-9 );
	reference()->destroy( engine );
	rb_particles_destroy( &particles );
}

// Three equal unit disks of mass m: m_red = m / 2, so T_c = 2 pi sqrt(m / (2 k)).
static void make_triplet( rbParticles* particles, double mass )
{
	double x[3] = { -2.0, 0.0, 2.0 }, v[3] = { 0.0, 0.0, 0.0 }, m[3] = { mass, mass, mass };
	make_row( particles, 3, x, v, m );
}

// The bound of engine_reference.c for equal disks of mass m: each touches at most 6 disks and
// the wall, so lambda = k (6 (1/m + 1/m) + 1/m) = 13 k / m and Gamma = gamma (6 + 1), and
// symplectic Euler is stable for h < 4 / (Gamma + sqrt(Gamma^2 + 4 lambda)).
static double equal_disk_dt_max( double k, double gamma, double m )
{
	double lambda = 13.0 * k / m, Gamma = 7.0 * gamma;
	return 4.0 / ( Gamma + sqrt( Gamma * Gamma + 4.0 * lambda ) );
}

static void default_dt_is_a_twentieth_of_the_contact_period( void** state )
{
	(void)state;
	const double masses[] = { 1.0, 0.5 };
	for ( int c = 0; c < 2; ++c )
	{
		rbParams params = test_params();
		rbParticles particles;
		make_triplet( &particles, masses[c] );
		double dt = 0.0;
		char note[256] = "";
		rbError error;
		assert_int_equal( reference()->choose_dt( &params, &particles, &dt, note, sizeof( note ), &error ), RB_OK );
		double period = 2.0 * M_PI * sqrt( 0.5 * masses[c] / params.stiffness );
		assert_float_equal( dt, period / 20.0, 1e-15 );
		assert_true( dt < equal_disk_dt_max( params.stiffness, params.damping, masses[c] ) );
		assert_non_null( strstr( note, "T_c / 20" ) );
		rb_particles_destroy( &particles );
	}
}

// Far above critical damping the damped mode is the tighter limit: dt = 3/4 of the bound.
static void default_dt_respects_the_bound_under_heavy_damping( void** state )
{
	(void)state;
	rbParams params = test_params();
	params.damping = 2000.0;
	params.friction = 0.3;
	rbParticles particles;
	make_triplet( &particles, 1.0 );
	double dt = 0.0;
	char note[256] = "";
	rbError error;
	assert_int_equal( reference()->choose_dt( &params, &particles, &dt, note, sizeof( note ), &error ), RB_OK );
	assert_float_equal( dt, 0.75 * equal_disk_dt_max( params.stiffness, params.damping, 1.0 ), 1e-15 );
	assert_non_null( strstr( note, "stability limit" ) );
	assert_non_null( strstr( note, "friction ignored" ) );
	rb_particles_destroy( &particles );
}

static void user_dt_is_used_below_the_bound_and_refused_above( void** state )
{
	(void)state;
	rbParams params = test_params();
	rbParticles particles;
	make_triplet( &particles, 1.0 );
	double bound = equal_disk_dt_max( params.stiffness, params.damping, 1.0 ); // 0.0046418 tau
	double dt = 0.0;
	char note[256] = "";
	rbError error;

	params.dt = 0.99 * bound;
	assert_int_equal( reference()->choose_dt( &params, &particles, &dt, note, sizeof( note ), &error ), RB_OK );
	assert_float_equal( dt, params.dt, 0.0 );
	assert_non_null( strstr( note, "run.dt" ) );

	params.dt = 1.01 * bound;
	error.message[0] = '\0';
	assert_int_equal( reference()->choose_dt( &params, &particles, &dt, note, sizeof( note ), &error ), RB_ERR_INPUT );
	assert_int_equal( strncmp( error.message, "parameters: error: run.dt: ", 27 ), 0 );
	char expected[128];
	snprintf( expected, sizeof( expected ), "(got %g, expected at most %.4g)", params.dt, bound );
	assert_non_null( strstr( error.message, expected ) );
	assert_null( strchr( error.message, '\n' ) );

	// Half the mass: the bound tightens as sqrt(m) (almost: the damping part does not scale).
	params.dt = 0.99 * bound;
	rb_particles_destroy( &particles );
	make_triplet( &particles, 0.5 );
	assert_int_equal( reference()->choose_dt( &params, &particles, &dt, note, sizeof( note ), &error ), RB_ERR_INPUT );
	rb_particles_destroy( &particles );
}

// A close-packed triangular cluster held by its own attraction: every bond at delta = A / k, so
// the lattice is at rest. Returns the largest displacement after step_count steps of a 1e-7
// perturbation, or INFINITY when the engine reports divergence.
static double packed_cluster_growth( double dt, int step_count )
{
	enum { SIDE = 12 };
	rbParams params = test_params();
	params.radius = 20.0;
	double spacing = 1.0 - params.attraction / params.stiffness;
	rbParticles particles;
	assert_int_equal( rb_particles_create( &particles, SIDE * SIDE, NULL ), RB_OK );
	double x0[SIDE * SIDE], y0[SIDE * SIDE];
	uint32_t seed = 12345;
	for ( int row = 0; row < SIDE; ++row )
	{
		for ( int col = 0; col < SIDE; ++col )
		{
			int i = row * SIDE + col;
			x0[i] = spacing * ( col + 0.5 * row - 0.5 * SIDE );
			y0[i] = spacing * 0.5 * sqrt( 3.0 ) * ( row - 0.5 * SIDE );
			seed = seed * 1664525u + 1013904223u;
			particles.x[i] = x0[i] + 1.0e-7 * ( (double)seed / 4294967296.0 - 0.5 );
			seed = seed * 1664525u + 1013904223u;
			particles.y[i] = y0[i] + 1.0e-7 * ( (double)seed / 4294967296.0 - 0.5 );
			particles.diameter[i] = 1.0;
			particles.mass[i] = 1.0;
		}
	}
	rbEngine* engine = create( &params, &particles, dt, NULL );
	rbError error;
	double growth = 0.0;
	for ( int n = 0; n < step_count; ++n )
	{
		if ( step( engine, &params, 1.0, dt, &error ) != RB_OK )
		{
			growth = INFINITY;
			break;
		}
	}
	if ( isfinite( growth ) )
	{
		reference()->read_state( engine, &particles );
		for ( int i = 0; i < SIDE * SIDE; ++i )
		{
			growth = fmax( growth, hypot( particles.x[i] - x0[i], particles.y[i] - y0[i] ) );
		}
	}
	reference()->destroy( engine );
	rb_particles_destroy( &particles );
	return growth;
}

// For equal disks the dashpot matrix is (gamma m / 2k) times the stiffness matrix, so the modes
// decouple: a mode of rate lambda is damped at Gamma = gamma m lambda / (2 k). The stiffest mode of
// the triangular lattice has lambda = 6 k/m (zone edge, M point), hence Gamma = 3 gamma, and
// symplectic Euler with the explicit dashpot loses it at h = 4 / (Gamma + sqrt(Gamma^2 + 4 lambda))
// = 0.00822 tau. The cluster is stable just below that step and amplifies its perturbation a
// thousandfold just above it; the engine's bound (0.00464 tau) lies safely below, so the dt
// that the lattice cannot take is refused.
static void lattice_loses_stability_where_symplectic_euler_predicts( void** state )
{
	(void)state;
	double k = 5000.0, gamma = 40.0, m = 1.0;
	double lambda = 6.0 * k / m, Gamma = 0.5 * gamma * m * lambda / k;
	double lattice_limit = 4.0 / ( Gamma + sqrt( Gamma * Gamma + 4.0 * lambda ) );
	double bound = equal_disk_dt_max( k, gamma, m );
	assert_true( bound < lattice_limit );
	assert_true( packed_cluster_growth( 0.99 * bound, 3000 ) < 1.0e-6 );
	assert_true( packed_cluster_growth( 0.98 * lattice_limit, 3000 ) < 1.0e-6 );
	assert_true( packed_cluster_growth( 1.05 * lattice_limit, 3000 ) > 1.0e-5 );

	rbParams params = test_params();
	params.dt = 1.05 * lattice_limit;
	rbParticles particles;
	make_triplet( &particles, m );
	double dt;
	char note[256];
	rbError error;
	assert_int_equal( reference()->choose_dt( &params, &particles, &dt, note, sizeof( note ), &error ), RB_ERR_INPUT );
	rb_particles_destroy( &particles );
}

static uint64_t hash_state( const rbParticles* particles )
{
	uint64_t hash = 1469598103934665603ull; // FNV-1a
	const double* arrays[] = { particles->x, particles->y, particles->vx, particles->vy };
	for ( int a = 0; a < 4; ++a )
	{
		const unsigned char* bytes = (const unsigned char*)arrays[a];
		for ( size_t b = 0; b < (size_t)particles->count * sizeof( double ); ++b )
		{
			hash = ( hash ^ bytes[b] ) * 1099511628211ull;
		}
	}
	return hash;
}

// A raft swept against the wall by the flow: contacts, wall, attraction and drag all act.
static uint64_t raft_hash( int thread_count, double* moved )
{
	rbParams params = test_params();
	params.radius = 12.0;
	params.phi_init = 0.5;
	params.phi_rcp = 0.84;
	params.seed = 3;
	rbInitDef init_def = rb_init_make( &params );
	rbParticles particles;
	rbInitReport report;
	rbError error;
	assert_int_equal( rb_init_build( &init_def, &particles, &report, &error ), RB_OK );
	double x0[1024];
	assert_true( particles.count <= 1024 );
	memcpy( x0, particles.x, (size_t)particles.count * sizeof( double ) );
	double dt;
	char note[256];
	assert_int_equal( reference()->choose_dt( &params, &particles, &dt, note, sizeof( note ), &error ), RB_OK );
	rbTaskPool* pool = NULL;
	assert_int_equal( rb_tasks_create( &pool, thread_count, &error ), RB_OK );
	rbEngine* engine = create( &params, &particles, dt, pool );
	double t = 20.0; // R_s = 15.4 d: the whole raft is inside the front
	for ( int n = 0; n < 300; ++n )
	{
		assert_int_equal( step( engine, &params, t, dt, &error ), RB_OK );
		t += dt;
	}
	reference()->read_state( engine, &particles );
	*moved = 0.0;
	for ( int i = 0; i < particles.count; ++i )
	{
		*moved = fmax( *moved, fabs( particles.x[i] - x0[i] ) );
	}
	uint64_t hash = hash_state( &particles );
	reference()->destroy( engine );
	rb_tasks_destroy( pool );
	rb_particles_destroy( &particles );
	return hash;
}

static void same_state_for_any_thread_count( void** state )
{
	(void)state;
	double moved1, moved2, moved3;
	uint64_t one = raft_hash( 1, &moved1 );
	uint64_t two = raft_hash( 2, &moved2 );
	uint64_t three = raft_hash( 3, &moved3 );
	assert_true( moved1 > 0.1 ); // the run did something
	assert_true( one == two );
	assert_true( one == three );
}

// A small compaction run from t_hat at the default dt: the front sweeps disks into a band at
// speeds up to about 1 d/tau, and no overlap ever reaches 1% of d.
static void compaction_keeps_overlaps_below_one_percent( void** state )
{
	(void)state;
	rbParams params = test_params();
	params.radius = 20.0;
	params.phi_init = 0.3;
	params.phi_rcp = 0.84;
	rbInitDef init_def = rb_init_make( &params );
	rbParticles particles;
	rbInitReport report;
	rbError error;
	assert_int_equal( rb_init_build( &init_def, &particles, &report, &error ), RB_OK );
	double dt;
	char note[256];
	assert_int_equal( reference()->choose_dt( &params, &particles, &dt, note, sizeof( note ), &error ), RB_OK );
	rbEngine* engine = create( &params, &particles, dt, NULL );
	rbCells cells;
	assert_int_equal( rb_cells_create( &cells, params.radius, 1.2, particles.count, &error ), RB_OK );
	// R_s = 1.628 t^(3/4): from R_s = 1 d to R_s = 15 d.
	double t = pow( 1.0 / 1.628, 4.0 / 3.0 ), t_end = pow( 15.0 / 1.628, 4.0 / 3.0 );
	double deepest = 0.0;
	double band_speed = 0.0;
	for ( long n = 0; t < t_end; ++n, t += dt )
	{
		assert_int_equal( step( engine, &params, t, dt, &error ), RB_OK );
		if ( n % 20 == 0 )
		{
			reference()->read_state( engine, &particles );
			rb_cells_build( &cells, particles.x, particles.y, particles.count );
			deepest = fmax( deepest, rb_forces_max_overlap( &cells, &particles, NULL ) );
			for ( int i = 0; i < particles.count; ++i )
			{
				band_speed = fmax( band_speed, hypot( particles.vx[i], particles.vy[i] ) );
			}
		}
	}
	assert_true( band_speed > 0.5 );   // the sweep was fast
	assert_true( deepest > 1.0e-4 );   // contacts were made
	assert_true( deepest < 1.0e-2 );
	rb_cells_destroy( &cells );
	reference()->destroy( engine );
	rb_particles_destroy( &particles );
}

int main( void )
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test( registered_without_a_library ),
		cmocka_unit_test( unknown_engine_names_where_and_lists_the_registered_ones ),
		cmocka_unit_test( attracting_pair_settles_at_force_over_stiffness ),
		cmocka_unit_test( separated_pair_feels_the_attraction_law_within_its_range ),
		cmocka_unit_test( head_on_collision_has_the_dashpot_restitution ),
		cmocka_unit_test( wall_bounce_has_the_dashpot_restitution ),
		cmocka_unit_test( free_disk_relaxes_onto_the_fluid_implicitly ),
		cmocka_unit_test( flow_presses_a_disk_into_the_wall ),
		cmocka_unit_test( drag_region_front_leaves_disks_ahead_undamped ),
		cmocka_unit_test( default_dt_is_a_twentieth_of_the_contact_period ),
		cmocka_unit_test( default_dt_respects_the_bound_under_heavy_damping ),
		cmocka_unit_test( user_dt_is_used_below_the_bound_and_refused_above ),
		cmocka_unit_test( lattice_loses_stability_where_symplectic_euler_predicts ),
		cmocka_unit_test( same_state_for_any_thread_count ),
		cmocka_unit_test( compaction_keeps_overlaps_below_one_percent ),
	};
	return cmocka_run_group_tests( tests, NULL, NULL );
}
