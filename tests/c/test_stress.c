// Unit tests of the per-disk virials (stress.h, run.stress) of both engines on configurations
// whose answer is known by hand: a pair held by the attraction alone, a pair pressed together
// by a known drag, a disk pressed into the wall, a hexagonal patch held together by its cohesion
// (isotropic pressure sqrt(3) A / r), a hexagonal patch squeezed by an inward flow (the virial
// theorem), and, for the reference engine, a statically compressed hexagonal lattice (pressure
// sqrt(3) k_n delta / a). The expected values come from the forces of the model written out,
// never from the code under test.
#include "cells.h"
#include "engine.h"
#include "flow.h"
#include "forces.h"
#include "params.h"
#include "particles.h"
#include "stress.h"
#include "tasks.h"

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#define WALL_RADIUS 20.0
#define HEX_COUNT 19 // a disk and its two rings

static const char* const engine_names[] = { "box2d", "reference" };

typedef struct rbStressCase
{
	rbParams params;
	const rbEngineClass* engine_class;
	rbEngine* engine;
	rbTaskPool* pool;
	rbParticles particles;
	rbVirial contact;
	rbVirial attraction;
	double wall_force;
	double dt;
} rbStressCase;

static rbParams case_params( const char* engine )
{
	rbParams params = rb_params_default();
	snprintf( params.engine, sizeof( params.engine ), "%s", engine );
	params.radius = WALL_RADIUS;
	params.sleep = false; // Box2D keeps a sleeper's impulses frozen: measure the awake solver
	params.stress = true;
	return params;
}

// Unit disks of unit mass at rest at the given centres (d).
static void case_create( rbStressCase* c, const char* engine, const rbParams* params, int count,
						 const double ( *centre )[2] )
{
	memset( c, 0, sizeof( *c ) );
	c->params = *params;
	c->engine_class = rb_engine_find( engine );
	assert_non_null( c->engine_class );
	assert_non_null( c->engine_class->contact_virial );
	assert_int_equal( rb_tasks_create( &c->pool, 1, NULL ), RB_OK );
	assert_int_equal( rb_particles_create( &c->particles, count, NULL ), RB_OK );
	for ( int i = 0; i < count; ++i )
	{
		c->particles.x[i] = centre[i][0];
		c->particles.y[i] = centre[i][1];
		c->particles.diameter[i] = 1.0;
		c->particles.mass[i] = 1.0;
	}
	char note[256];
	rbError error;
	assert_int_equal( c->engine_class->choose_dt( &c->params, &c->particles, &c->dt, note, sizeof( note ), &error ),
					  RB_OK );
	rbEngineDef def = {
		.params = &c->params, .initial = &c->particles, .dt = c->dt, .thread_count = 1, .pool = c->pool };
	assert_int_equal( c->engine_class->create( &def, &c->engine, &error ), RB_OK );
	assert_int_equal( rb_virial_create( &c->contact, count, NULL ), RB_OK );
	assert_int_equal( rb_virial_create( &c->attraction, count, NULL ), RB_OK );
}

static void case_destroy( rbStressCase* c )
{
	c->engine_class->destroy( c->engine );
	rb_virial_destroy( &c->contact );
	rb_virial_destroy( &c->attraction );
	rb_particles_destroy( &c->particles );
	rb_tasks_destroy( c->pool );
}

// Steps for duration under a fixed flow state, then reads the state and both virials.
static void case_run( rbStressCase* c, const rbFlowState* flow, double duration )
{
	rbError error;
	long long steps = (long long)ceil( duration / c->dt - 1e-9 );
	for ( long long n = 0; n < steps; ++n )
	{
		assert_int_equal( c->engine_class->step( c->engine, flow, (double)n * c->dt, c->dt, &error ), RB_OK );
	}
	c->engine_class->read_state( c->engine, &c->particles );
	assert_int_equal( c->engine_class->contact_virial( c->engine, &c->contact, &c->wall_force, &error ), RB_OK );
	rbForceDef forces = rb_forces_make( &c->params );
	rbCells cells;
	assert_int_equal( rb_cells_create( &cells, c->params.radius, rb_forces_cutoff( &forces, 1.0 ),
									   c->particles.count, NULL ),
					  RB_OK );
	rb_cells_build( &cells, c->particles.x, c->particles.y, c->particles.count );
	rb_stress_attraction( &forces, &cells, &c->particles, &c->attraction, NULL );
	rb_cells_destroy( &cells );
}

// The fluid at rest, a drag c on every disk.
static rbFlowState still_water( double drag )
{
	rbFlowState flow = { .front_radius = 0.0, .front_speed = 0.0, .drag_coefficient = drag, .drag_radius = INFINITY };
	return flow;
}

// The water moving radially at speed (outward when > 0) everywhere inside the wall.
static rbFlowState radial_water( double speed, double drag )
{
	rbFlowState flow = {
		.front_radius = 2.0 * WALL_RADIUS, .front_speed = speed, .drag_coefficient = drag, .drag_radius = INFINITY };
	return flow;
}

static void assert_close( double got, double expected, double tolerance, const char* what, const char* engine )
{
	if ( fabs( got - expected ) > tolerance )
	{
		fail_msg( "%s (%s): got %.6g, expected %.6g +- %.2g", what, engine, got, expected, tolerance );
	}
}

// Two touching unit disks, fluid at rest, attraction A = 1 k (constant law): at rest the contact
// pushes each disk with exactly A, so with r = |x_1 - x_0| (1 - overlap) each disk's contact
// virial is (1/2) A r e_x (x) e_x and its attraction's the opposite: the pair carries no net
// stress, as a body under no external load must.
static void pair_held_by_the_attraction_alone( void** state )
{
	(void)state;
	for ( int e = 0; e < 2; ++e )
	{
		rbParams params = case_params( engine_names[e] );
		const double centre[][2] = { { -0.5, 0.0 }, { 0.5, 0.0 } };
		rbStressCase c;
		case_create( &c, engine_names[e], &params, 2, centre );
		rbFlowState flow = still_water( 2.0 );
		case_run( &c, &flow, 20.0 );
		double r = c.particles.x[1] - c.particles.x[0];
		assert_true( r > 0.98 && r < 1.0 ); // in contact, barely overlapping
		double A = params.attraction;
		for ( int i = 0; i < 2; ++i )
		{
			// Box2D's float32 impulses and soft contacts: 0.2% of A; the springs: exact to 1e-6.
			double tolerance = e == 0 ? 2e-3 : 1e-6;
			assert_close( c.contact.xx[i], 0.5 * A * r, tolerance, "contact W_xx", engine_names[e] );
			assert_close( c.contact.yy[i], 0.0, tolerance, "contact W_yy", engine_names[e] );
			assert_close( c.contact.xy[i], 0.0, tolerance, "contact W_xy", engine_names[e] );
			assert_close( c.attraction.xx[i], -0.5 * A * r, 1e-9, "attraction W_xx", engine_names[e] );
			assert_close( c.attraction.yy[i] + c.attraction.xy[i], 0.0, 1e-9, "attraction W_yy, W_xy",
						  engine_names[e] );
		}
		assert_close( c.wall_force, 0.0, 0.0, "wall force", engine_names[e] );
		case_destroy( &c );
	}
}

// Two touching disks either side of the origin, no attraction, the water flowing inward at U
// under the drag c: at rest each disk is pushed towards the other by the drag c U, so the contact
// carries the load L = c U and each disk's virial is (1/2) L r n (x) n, n the pair's direction
// (the pair may turn about the origin: the flow is radial). A pair pressed into the wall this way
// buckles (the inner disk slides off the outer one), so the wall has its own case below.
static void pair_in_contact_under_a_known_load( void** state )
{
	(void)state;
	for ( int e = 0; e < 2; ++e )
	{
		rbParams params = case_params( engine_names[e] );
		params.attraction = 0.0;
		const double centre[][2] = { { -0.5, 0.0 }, { 0.5, 0.0 } };
		rbStressCase c;
		case_create( &c, engine_names[e], &params, 2, centre );
		double speed = -0.5, drag = 4.0, load = -speed * drag; // 2 k on each disk
		rbFlowState flow = radial_water( speed, drag );
		case_run( &c, &flow, 20.0 );
		double dx = c.particles.x[1] - c.particles.x[0], dy = c.particles.y[1] - c.particles.y[0];
		double r = hypot( dx, dy ), nx = dx / r, ny = dy / r;
		// Box2D: float32 impulses and soft contacts, 0.5% of the load; the springs: exact.
		double tolerance = e == 0 ? 5e-3 * load : 1e-6;
		for ( int i = 0; i < 2; ++i )
		{
			assert_close( c.contact.xx[i], 0.5 * r * load * nx * nx, tolerance, "W_xx", engine_names[e] );
			assert_close( c.contact.yy[i], 0.5 * r * load * ny * ny, tolerance, "W_yy", engine_names[e] );
			assert_close( c.contact.xy[i], 0.5 * r * load * nx * ny, tolerance, "W_xy", engine_names[e] );
			assert_close( c.attraction.xx[i], 0.0, 0.0, "attraction off", engine_names[e] );
		}
		assert_close( c.wall_force, 0.0, 0.0, "wall force", engine_names[e] );
		case_destroy( &c );
	}
}

// One disk on the x axis pressed into the wall by the outward flow U under the drag c: the wall
// pushes back with L = c U at the branch b = R_sys - x, so the wall force is L and the disk's
// virial L b e_x (x) e_x (the whole of it: the wall is no disk to share it with).
static void disk_pressed_into_the_wall_by_a_known_drag( void** state )
{
	(void)state;
	for ( int e = 0; e < 2; ++e )
	{
		rbParams params = case_params( engine_names[e] );
		params.attraction = 0.0;
		const double centre[][2] = { { WALL_RADIUS - 0.5, 0.0 } };
		rbStressCase c;
		case_create( &c, engine_names[e], &params, 1, centre );
		double speed = 0.5, drag = 4.0, load = speed * drag;
		rbFlowState flow = radial_water( speed, drag );
		case_run( &c, &flow, 20.0 );
		double ri = hypot( c.particles.x[0], c.particles.y[0] );
		double branch = WALL_RADIUS - ri;
		assert_true( branch > 0.49 && branch < 0.5 + 0.01 ); // touching the wall
		double tolerance = e == 0 ? 5e-3 * load : 1e-6;
		assert_close( c.wall_force, load, tolerance, "wall force", engine_names[e] );
		assert_close( c.contact.xx[0], branch * load, tolerance, "W_xx", engine_names[e] );
		assert_close( c.contact.yy[0], 0.0, tolerance, "W_yy", engine_names[e] );
		assert_close( c.contact.xy[0], 0.0, tolerance, "W_xy", engine_names[e] );
		case_destroy( &c );
	}
}

// A unit disk at the origin and its two hexagonal rings at spacing a (19 disks).
static void hex_patch( double a, double ( *centre )[2] )
{
	int n = 0;
	centre[n][0] = centre[n][1] = 0.0;
	++n;
	for ( int k = 0; k < 6; ++k )
	{
		double angle = k * M_PI / 3.0, next = ( k + 1 ) * M_PI / 3.0;
		centre[n][0] = a * cos( angle ), centre[n][1] = a * sin( angle ), ++n;
		// The second ring: the corner 2a e_k and the midpoint a (e_k + e_k+1).
		centre[n][0] = 2.0 * a * cos( angle ), centre[n][1] = 2.0 * a * sin( angle ), ++n;
		centre[n][0] = a * ( cos( angle ) + cos( next ) ), centre[n][1] = a * ( sin( angle ) + sin( next ) ), ++n;
	}
	assert_int_equal( n, HEX_COUNT );
}

// A touching hexagonal patch at rest in still water, held by its cohesion alone. Every bond
// then carries the contact force A (that solves every disk's balance and, the patch being a
// rigid network, is the solution), second neighbours (sqrt 3 d apart) are out of range, and the
// central disk's six bonds give W = (1/2) A r sum_k n_k (x) n_k = (3/2) A r I: an isotropic
// contact pressure p = tr W / (2 A_cell) = sqrt(3) A / r for its hexagonal cell A_cell = (sqrt 3 / 2)
// r^2, cancelled by the attraction's. The patch's 42 bonds sum to tr W = 42 A r.
static void hexagonal_patch_held_by_its_cohesion_is_isotropic( void** state )
{
	(void)state;
	for ( int e = 0; e < 2; ++e )
	{
		rbParams params = case_params( engine_names[e] );
		double centre[HEX_COUNT][2];
		hex_patch( 1.0, centre );
		rbStressCase c;
		case_create( &c, engine_names[e], &params, HEX_COUNT, centre );
		rbFlowState flow = still_water( 2.0 );
		case_run( &c, &flow, 30.0 );
		double A = params.attraction;
		double r = hypot( c.particles.x[1] - c.particles.x[0], c.particles.y[1] - c.particles.y[0] );
		double cell = 0.5 * sqrt( 3.0 ) * r * r;
		double pressure = ( c.contact.xx[0] + c.contact.yy[0] ) / ( 2.0 * cell );
		double tolerance = e == 0 ? 0.01 : 1e-5; // Box2D: 1% of A (its iterative solver); springs: exact
		assert_close( pressure, sqrt( 3.0 ) * A / r, tolerance * sqrt( 3.0 ), "central contact pressure",
					  engine_names[e] );
		assert_close( c.contact.xx[0] - c.contact.yy[0], 0.0, tolerance, "central W_xx - W_yy", engine_names[e] );
		assert_close( c.contact.xy[0], 0.0, tolerance, "central W_xy", engine_names[e] );
		double attraction = ( c.attraction.xx[0] + c.attraction.yy[0] ) / ( 2.0 * cell );
		assert_close( attraction, -sqrt( 3.0 ) * A, 1e-3, "central attraction pressure", engine_names[e] );
		double trace = 0.0, total = 0.0;
		for ( int i = 0; i < HEX_COUNT; ++i )
		{
			trace += c.contact.xx[i] + c.contact.yy[i];
			total += c.contact.xx[i] + c.contact.yy[i] + c.attraction.xx[i] + c.attraction.yy[i];
		}
		assert_close( trace, 42.0 * A * r, 42.0 * tolerance, "sum of tr W over the patch", engine_names[e] );
		assert_close( total, 0.0, 42.0 * tolerance, "contact + attraction over the patch", engine_names[e] );
		case_destroy( &c );
	}
}

// The same patch without attraction, squeezed by water flowing inward at U under the drag c:
// at rest every disk but the central one (u = 0 at the origin) is pushed towards the centre by
// F_i = -c U e_r, and the virial theorem of a body at rest, sum_i W_i = -sum_i x_i (x) F_i,
// gives sum_i tr W_i = c U sum_i |x_i| and, by the patch's six-fold symmetry, equal xx and yy
// sums: an isotropic compression whose size the positions alone fix.
static void squeezed_patch_obeys_the_virial_theorem( void** state )
{
	(void)state;
	for ( int e = 0; e < 2; ++e )
	{
		rbParams params = case_params( engine_names[e] );
		params.attraction = 0.0;
		double centre[HEX_COUNT][2];
		hex_patch( 1.0, centre );
		rbStressCase c;
		case_create( &c, engine_names[e], &params, HEX_COUNT, centre );
		double speed = -0.5, drag = 4.0;
		rbFlowState flow = radial_water( speed, drag );
		case_run( &c, &flow, 30.0 );
		double sum_r = 0.0, xx = 0.0, yy = 0.0, xy = 0.0;
		for ( int i = 0; i < HEX_COUNT; ++i )
		{
			sum_r += hypot( c.particles.x[i], c.particles.y[i] );
			xx += c.contact.xx[i];
			yy += c.contact.yy[i];
			xy += c.contact.xy[i];
		}
		double expected = -speed * drag * sum_r; // 2 k x 28.39 d = 56.8 k d
		double tolerance = ( e == 0 ? 5e-3 : 1e-5 ) * expected;
		assert_close( xx + yy, expected, tolerance, "sum of tr W", engine_names[e] );
		assert_close( xx - yy, 0.0, tolerance, "sum of W_xx - W_yy", engine_names[e] );
		assert_close( xy, 0.0, tolerance, "sum of W_xy", engine_names[e] );
		case_destroy( &c );
	}
}

// The reference engine's springs without a step: a hexagonal patch at spacing a = 0.99 d, at
// rest, overlaps every bond by delta = 0.01 d and pushes with k_n delta; the central disk's
// W = (3/2) a k_n delta I and its pressure sqrt(3) k_n delta / a, exactly.
static void statically_compressed_lattice_has_the_spring_pressure( void** state )
{
	(void)state;
	rbParams params = case_params( "reference" );
	double a = 0.99;
	double centre[HEX_COUNT][2];
	hex_patch( a, centre );
	rbStressCase c;
	case_create( &c, "reference", &params, HEX_COUNT, centre );
	rbError error;
	assert_int_equal( c.engine_class->contact_virial( c.engine, &c.contact, &c.wall_force, &error ), RB_OK );
	double delta = 1.0 - a, force = params.stiffness * delta;
	double cell = 0.5 * sqrt( 3.0 ) * a * a;
	double pressure = ( c.contact.xx[0] + c.contact.yy[0] ) / ( 2.0 * cell );
	assert_close( pressure, sqrt( 3.0 ) * force / a, 1e-9 * force, "central pressure", "reference" );
	assert_close( c.contact.xx[0], 1.5 * a * force, 1e-9 * force, "central W_xx", "reference" );
	assert_close( c.contact.xy[0], 0.0, 1e-9 * force, "central W_xy", "reference" );
	case_destroy( &c );
}

// The equation-of-state run's wall (eos.wall_speed): one disk, no attraction, still water under
// the drag c, pushed inward by the wall moving at v. Once it moves with the wall, the wall's
// push balances the drag: wall force c v, the disk's edge on the wall, its speed v, and its
// virial (R_w - r) c v e_r (x) e_r. A static wall (the flow's wall_radius 0) pushes nothing.
static void moving_wall_pushes_a_disk_against_the_drag( void** state )
{
	(void)state;
	for ( int e = 0; e < 2; ++e )
	{
		rbParams params = case_params( engine_names[e] );
		params.attraction = 0.0;
		params.wall_speed = 0.05;
		const double centre[][2] = { { WALL_RADIUS - 1.0, 0.0 } };
		rbStressCase c;
		case_create( &c, engine_names[e], &params, 1, centre );
		double drag = 4.0, speed = params.wall_speed;
		rbError error;
		double duration = 30.0;
		long long steps = (long long)ceil( duration / c.dt - 1e-9 );
		for ( long long n = 0; n < steps; ++n )
		{
			double t_mid = ( (double)n + 0.5 ) * c.dt;
			rbFlowState flow = still_water( drag );
			flow.wall_radius = WALL_RADIUS - speed * t_mid;
			flow.wall_speed = speed;
			assert_int_equal( c.engine_class->step( c.engine, &flow, (double)n * c.dt, c.dt, &error ), RB_OK );
		}
		c.engine_class->read_state( c.engine, &c.particles );
		assert_int_equal( c.engine_class->contact_virial( c.engine, &c.contact, &c.wall_force, &error ), RB_OK );
		double wall = WALL_RADIUS - speed * (double)steps * c.dt;
		double r = hypot( c.particles.x[0], c.particles.y[0] );
		double load = drag * speed; // 0.2 k
		// Box2D: the soft contact and float32, 1% of the load; the springs: the overlap's creep.
		double tolerance = e == 0 ? 1e-2 * load : 1e-4 * load;
		assert_close( r + 0.5, wall, 0.01, "disk edge on the moving wall", engine_names[e] );
		assert_close( c.particles.vx[0], -speed, 1e-3 * speed + 1e-6, "disk speed", engine_names[e] );
		assert_close( c.wall_force, load, tolerance, "wall force", engine_names[e] );
		assert_close( c.contact.xx[0], ( wall - r ) * load, tolerance, "W_xx", engine_names[e] );
		case_destroy( &c );
	}
}

// The flow of the equation-of-state run: no front, the fluid at rest, the drag eos.drag, the wall
// at R_sys - v (t - t_hat); the relaxation before it leaves the wall at R_sys.
static void eos_flow_moves_the_wall_only( void** state )
{
	(void)state;
	rbParams params = rb_params_default();
	params.radius = 50.0;
	params.wall_speed = 0.01;
	params.eos_drag = 0.3;
	rbFlow flow = rb_flow_make( &params );
	double t_hat = rb_flow_time_at_radius( &flow, 1.0 );
	assert_close( flow.t_start, t_hat, 0.0, "t_start", "flow" );
	rbFlowState s = rb_flow_state( &flow, t_hat + 100.0 );
	assert_close( s.wall_radius, 49.0, 1e-12, "wall radius", "flow" );
	assert_close( s.wall_speed, 0.01, 0.0, "wall speed", "flow" );
	assert_close( s.drag_coefficient, 0.3, 0.0, "drag", "flow" );
	assert_close( s.front_speed + s.front_radius, 0.0, 0.0, "no front", "flow" );
	rbFlowState rest = rb_flow_at_rest( &flow, t_hat );
	assert_close( rest.wall_radius, 0.0, 0.0, "relaxation: wall at R_sys", "flow" );
	assert_close( rest.drag_coefficient, 0.3, 0.0, "relaxation drag", "flow" );
	params.wall_speed = 0.0;
	flow = rb_flow_make( &params );
	assert_close( rb_flow_state( &flow, 10.0 ).wall_radius, 0.0, 0.0, "surfactant run: no moving wall", "flow" );
}

// The equation-of-state run with Box2D needs every disk awake, and a compression that ends.
static void eos_refuses_sleep_and_an_empty_compression( void** state )
{
	(void)state;
	rbParams params = rb_params_default();
	params.wall_speed = 0.001;
	rbError error;
	assert_int_equal( rb_params_validate( &params, &error ), RB_ERR_INPUT );
	assert_non_null( strstr( error.message, "box2d.sleep" ) );
	params.sleep = false;
	assert_int_equal( rb_params_validate( &params, &error ), RB_OK );
	params.phi_end = params.phi_init;
	assert_int_equal( rb_params_validate( &params, &error ), RB_ERR_INPUT );
	assert_non_null( strstr( error.message, "eos.phi_end" ) );
}

// Before its first step Box2D has solved no contact: the virial is zero, not stale memory.
static void box2d_reports_nothing_before_its_first_step( void** state )
{
	(void)state;
	rbParams params = case_params( "box2d" );
	double centre[HEX_COUNT][2];
	hex_patch( 0.99, centre );
	rbStressCase c;
	case_create( &c, "box2d", &params, HEX_COUNT, centre );
	rbError error;
	assert_int_equal( c.engine_class->contact_virial( c.engine, &c.contact, &c.wall_force, &error ), RB_OK );
	for ( int i = 0; i < HEX_COUNT; ++i )
	{
		assert_true( c.contact.xx[i] == 0.0 && c.contact.yy[i] == 0.0 && c.contact.xy[i] == 0.0 );
	}
	case_destroy( &c );
}

// run.stress with box2d.disable_resting is refused: the disks taken out have no contacts.
static void stress_refuses_disks_out_of_box2d( void** state )
{
	(void)state;
	rbParams params = rb_params_default();
	params.stress = true;
	params.disable_resting = true;
	rbError error;
	assert_int_equal( rb_params_validate( &params, &error ), RB_ERR_INPUT );
	assert_non_null( strstr( error.message, "run.stress" ) );
	snprintf( params.engine, sizeof( params.engine ), "reference" );
	assert_int_equal( rb_params_validate( &params, &error ), RB_OK );
}

int main( void )
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test( pair_held_by_the_attraction_alone ),
		cmocka_unit_test( pair_in_contact_under_a_known_load ),
		cmocka_unit_test( disk_pressed_into_the_wall_by_a_known_drag ),
		cmocka_unit_test( hexagonal_patch_held_by_its_cohesion_is_isotropic ),
		cmocka_unit_test( squeezed_patch_obeys_the_virial_theorem ),
		cmocka_unit_test( statically_compressed_lattice_has_the_spring_pressure ),
		cmocka_unit_test( box2d_reports_nothing_before_its_first_step ),
		cmocka_unit_test( stress_refuses_disks_out_of_box2d ),
		cmocka_unit_test( moving_wall_pushes_a_disk_against_the_drag ),
		cmocka_unit_test( eos_flow_moves_the_wall_only ),
		cmocka_unit_test( eos_refuses_sleep_and_an_empty_compression ),
	};
	return cmocka_run_group_tests( tests, NULL, NULL );
}
