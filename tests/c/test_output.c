// Unit tests of the trajectory writer's checkpoint: what a frame stores, what --resume reads
// back, how a file cut in the middle of a frame is repaired, and what is refused.
#include "output.h"

#include <hdf5.h>

#include <errno.h>
#include <glob.h>

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#define COUNT 7

// Linked with -Wl,--wrap=calloc (Makefile): a calloc of exactly fail_calloc_count elements fails,
// which sends rb_output_resume down its out-of-memory path once the output is allocated; the
// sanitized build's leak check (make check-sanitize) sees whatever that path leaks.
static size_t fail_calloc_count = 0;
void* __real_calloc( size_t count, size_t size );
void* __wrap_calloc( size_t count, size_t size );

void* __wrap_calloc( size_t count, size_t size )
{
	return count != 0 && count == fail_calloc_count ? NULL : __real_calloc( count, size );
}

// Linked with -Wl,--wrap=getrandom too: while repeat_random is set, every draw gives the same
// bytes, so the writer's temporary names are known in advance (PATH.AAAAAA.part for zeros).
static bool repeat_random = false;
ssize_t __real_getrandom( void* buffer, size_t length, unsigned int flags );
ssize_t __wrap_getrandom( void* buffer, size_t length, unsigned int flags );

ssize_t __wrap_getrandom( void* buffer, size_t length, unsigned int flags )
{
	if ( repeat_random )
	{
		memset( buffer, 0, length );
		return (ssize_t)length;
	}
	return __real_getrandom( buffer, length, flags );
}

static char path[96];

static int make_path( void** state )
{
	(void)state;
	snprintf( path, sizeof( path ), "/tmp/raftbox-test-output-%d.h5", (int)getpid() );
	return 0;
}

static int remove_path( void** state )
{
	(void)state;
	unlink( path );
	return 0;
}

static void assert_contains( const char* haystack, const char* needle )
{
	if ( strstr( haystack, needle ) == NULL )
	{
		fail_msg( "\"%s\" does not contain \"%s\"", haystack, needle );
	}
}

// A state that differs in every array and from frame to frame, with values float32 cannot hold.
static void fill_state( rbParticles* particles, int frame )
{
	for ( int i = 0; i < particles->count; ++i )
	{
		double base = frame + 0.1 * i + 1.0 / 3.0;
		particles->x[i] = base;
		particles->y[i] = -base;
		particles->vx[i] = base * 1e-3;
		particles->vy[i] = -base * 1e-3 + 1e-12;
		particles->angle[i] = 0.5 * base;
		particles->angular_velocity[i] = -0.25 * base;
		particles->flags[i] = (uint8_t)( ( i + frame ) % 2 ? RB_PARTICLE_SWEPT : 0 );
		particles->diameter[i] = 0.8 + 0.05 * i;
		particles->mass[i] = particles->diameter[i] * particles->diameter[i];
	}
}

static rbRunInfo run_info( void )
{
	rbRunInfo info = {
		.raftbox_version = "test",
		.raftbox_build = "build-a",
		.raftbox_build_kind = "checkout",
		.engine_version = "none",
		.box2d_version = "none",
		.t_start = 0.5,
		.t_end = 1.5,
		.dt = 0.1,
		.step_count = 10,
		.thread_count = 1,
		.command_line = "test_output",
	};
	return info;
}

// Creates the file and writes frames 0 .. frame_count - 1 at steps 0, 2, 4, ...
// Creates the particles in frame 0's state and the file target for them; the caller closes it.
static rbStatus create_run( const char* target, rbParticles* particles, rbOutput** output, rbError* error )
{
	rbParams params = rb_params_default();
	params.radius = 12.0;
	rbRunInfo info = run_info();
	assert_int_equal( rb_particles_create( particles, COUNT, error ), RB_OK );
	fill_state( particles, 0 );
	return rb_output_create( output, target, false, &params, &info, particles, error );
}

static void write_run( int frame_count, rbParticles* particles )
{
	rbError error;
	rbOutput* output = NULL;
	assert_int_equal( create_run( path, particles, &output, &error ), RB_OK );
	for ( int frame = 0; frame < frame_count; ++frame )
	{
		fill_state( particles, frame );
		rbObservables observables = { .front_radius = frame, .drag_coefficient = 1.0, .max_overlap = 0.0 };
		assert_int_equal( rb_output_write_frame( output, 2 * frame, 0.5 + 0.2 * frame, particles, &observables, &error ),
						  RB_OK );
	}
	assert_int_equal( rb_output_close( output, false, "interrupted by test", &error ), RB_OK );
}

static long long read_long( hid_t file, const char* object, const char* name )
{
	long long value = -99;
	hid_t attribute = H5Aopen_by_name( file, object, name, H5P_DEFAULT, H5P_DEFAULT );
	assert_true( attribute >= 0 );
	assert_true( H5Aread( attribute, H5T_NATIVE_LLONG, &value ) >= 0 );
	H5Aclose( attribute );
	return value;
}

static hsize_t frames_of( hid_t file, const char* dataset_path )
{
	hid_t dataset = H5Dopen2( file, dataset_path, H5P_DEFAULT );
	hid_t space = H5Dget_space( dataset );
	hsize_t dims[3] = { 0 };
	H5Sget_simple_extent_dims( space, dims, NULL );
	H5Sclose( space );
	H5Dclose( dataset );
	return dims[0];
}

static void resume_restores_the_last_frame_exactly( void** state )
{
	(void)state;
	rbParticles written;
	write_run( 3, &written );
	assert_int_equal( access( path, F_OK ), 0 );
	char pattern[128];
	snprintf( pattern, sizeof( pattern ), "%s.*.part", path );
	glob_t found;
	assert_int_equal( glob( pattern, 0, NULL, &found ), GLOB_NOMATCH );

	rbError error;
	char* config = NULL;
	assert_int_equal( rb_checkpoint_read_config( path, &config, &error ), RB_OK );
	assert_non_null( config );
	assert_contains( config, "radius = 12\n" );
	free( config );

	rbOutput* output = NULL;
	rbParticles resumed;
	rbCheckpoint checkpoint;
	assert_int_equal( rb_output_resume( &output, path, "build-a", "checkout", &resumed, &checkpoint, &error ), RB_OK );
	assert_int_equal( checkpoint.frame_count, 3 );
	assert_int_equal( checkpoint.step, 4 );
	assert_float_equal( checkpoint.time, 0.5 + 0.2 * 2, 0.0 );
	assert_float_equal( checkpoint.dt, 0.1, 0.0 );
	assert_int_equal( checkpoint.step_count, 10 );
	assert_int_equal( resumed.count, COUNT );
	fill_state( &written, 2 );
	for ( int i = 0; i < COUNT; ++i )
	{
		// Bit for bit: the checkpoint is float64, unlike the float32 trajectory.
		assert_memory_equal( &resumed.x[i], &written.x[i], sizeof( double ) );
		assert_memory_equal( &resumed.y[i], &written.y[i], sizeof( double ) );
		assert_memory_equal( &resumed.vx[i], &written.vx[i], sizeof( double ) );
		assert_memory_equal( &resumed.vy[i], &written.vy[i], sizeof( double ) );
		assert_memory_equal( &resumed.angle[i], &written.angle[i], sizeof( double ) );
		assert_memory_equal( &resumed.angular_velocity[i], &written.angular_velocity[i], sizeof( double ) );
		assert_int_equal( resumed.flags[i], written.flags[i] );
		assert_float_equal( resumed.diameter[i], written.diameter[i], 0.0 );
		assert_float_equal( resumed.mass[i], written.mass[i], 0.0 );
	}
	rbObservables observables = { 0 };
	fill_state( &resumed, 3 );
	assert_int_equal( rb_output_write_frame( output, 6, 1.1, &resumed, &observables, &error ), RB_OK );
	assert_int_equal( rb_output_close( output, true, "completed", &error ), RB_OK );

	hid_t file = H5Fopen( path, H5F_ACC_RDONLY, H5P_DEFAULT );
	assert_true( file >= 0 );
	assert_int_equal( read_long( file, "checkpoint", "frames_complete" ), 4 );
	assert_int_equal( read_long( file, "checkpoint", "completed" ), 1 );
	assert_int_equal( read_long( file, "checkpoint", "resume_count" ), 1 );
	assert_int_equal( frames_of( file, "particles/trajectory/position/value" ), 4 );
	assert_int_equal( frames_of( file, "observables/max_overlap/time" ), 4 );
	H5Fclose( file );

	assert_int_equal( rb_checkpoint_read_config( path, &config, &error ), RB_ERR_INPUT );
	assert_contains( error.message, "the run completed" );
	rb_particles_destroy( &resumed );
	rb_particles_destroy( &written );
}

// A writer killed between extending the datasets and counting the frame leaves frames beyond
// frames_complete: resume cuts every series back.
static void resume_cuts_partial_frames( void** state )
{
	(void)state;
	rbParticles written;
	write_run( 2, &written );
	hid_t file = H5Fopen( path, H5F_ACC_RDWR, H5P_DEFAULT );
	assert_true( file >= 0 );
	hid_t dataset = H5Dopen2( file, "particles/trajectory/position/value", H5P_DEFAULT );
	hsize_t dims[3] = { 3, COUNT, 3 };
	assert_true( H5Dset_extent( dataset, dims ) >= 0 );
	H5Dclose( dataset );
	H5Fclose( file );

	rbError error;
	rbOutput* output = NULL;
	rbParticles resumed;
	rbCheckpoint checkpoint;
	assert_int_equal( rb_output_resume( &output, path, "build-a", "checkout", &resumed, &checkpoint, &error ), RB_OK );
	assert_int_equal( checkpoint.frame_count, 2 );
	assert_int_equal( rb_output_close( output, false, "interrupted by test", &error ), RB_OK );
	file = H5Fopen( path, H5F_ACC_RDONLY, H5P_DEFAULT );
	assert_int_equal( frames_of( file, "particles/trajectory/position/value" ), 2 );
	H5Fclose( file );
	rb_particles_destroy( &resumed );
	rb_particles_destroy( &written );
}

static void read_attribute( hid_t file, const char* name, char* value, size_t size )
{
	hid_t attribute = H5Aopen_by_name( file, "parameters", name, H5P_DEFAULT, H5P_DEFAULT );
	assert_true( attribute >= 0 );
	hid_t type = H5Aget_type( attribute );
	char* text = NULL;
	assert_true( H5Aread( attribute, type, &text ) >= 0 );
	snprintf( value, size, "%s", text );
	H5free_memory( text );
	H5Tclose( type );
	H5Aclose( attribute );
}

// Resumes the run at path as build of kind, closes it, and reads back
// /parameters@raftbox_build and @raftbox_build_kind.
static void resume_as( const char* build, const char* kind, char* recorded, char* recorded_kind, size_t size )
{
	rbError error;
	rbOutput* output = NULL;
	rbParticles resumed;
	rbCheckpoint checkpoint;
	assert_int_equal( rb_output_resume( &output, path, build, kind, &resumed, &checkpoint, &error ), RB_OK );
	assert_int_equal( rb_output_close( output, false, "interrupted by test", &error ), RB_OK );
	rb_particles_destroy( &resumed );
	hid_t file = H5Fopen( path, H5F_ACC_RDONLY, H5P_DEFAULT );
	assert_true( file >= 0 );
	read_attribute( file, "raftbox_build", recorded, size );
	read_attribute( file, "raftbox_build_kind", recorded_kind, size );
	H5Fclose( file );
}

// The file names the build that wrote it and each other build that resumed it, in order, and
// so their kinds (a checkout's build, a wheel's), each on its own.
static void resumes_by_other_builds_are_recorded( void** state )
{
	(void)state;
	rbParticles written;
	write_run( 2, &written );
	const char* resumers[4] = { "build-a", "build-b", "build-b", "build-b" };
	const char* kinds[4] = { "checkout", "checkout", "checkout", "wheel" };
	const char* expected[4] = { "build-a", "build-a, resumed by build-b", "build-a, resumed by build-b",
								"build-a, resumed by build-b" };
	const char* expected_kinds[4] = { "checkout", "checkout", "checkout", "checkout, resumed by wheel" };
	char build[128], kind[128];
	for ( int i = 0; i < 4; ++i )
	{
		resume_as( resumers[i], kinds[i], build, kind, sizeof( build ) );
		assert_string_equal( build, expected[i] );
		assert_string_equal( kind, expected_kinds[i] );
	}
	// A file from before the build record.
	hid_t file = H5Fopen( path, H5F_ACC_RDWR, H5P_DEFAULT );
	assert_true( H5Adelete_by_name( file, "parameters", "raftbox_build", H5P_DEFAULT ) >= 0 );
	assert_true( H5Adelete_by_name( file, "parameters", "raftbox_build_kind", H5P_DEFAULT ) >= 0 );
	H5Fclose( file );
	resume_as( "build-c", "wheel", build, kind, sizeof( build ) );
	assert_string_equal( build, "unknown, resumed by build-c" );
	assert_string_equal( kind, "unknown, resumed by wheel" );
	rb_particles_destroy( &written );
}

static void resume_refuses_what_it_cannot_continue( void** state )
{
	(void)state;
	rbParticles written;
	rbError error;
	rbOutput* output = NULL;
	rbParticles resumed;
	rbCheckpoint checkpoint;
	char* config = NULL;

	write_run( 0, &written );
	assert_int_equal( rb_output_resume( &output, path, "build-a", "checkout", &resumed, &checkpoint, &error ), RB_ERR_INPUT );
	assert_contains( error.message, "no complete frame" );
	rb_particles_destroy( &written );

	hid_t file = H5Fcreate( path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT );
	H5Fclose( file );
	assert_int_equal( rb_checkpoint_read_config( path, &config, &error ), RB_ERR_INPUT );
	assert_contains( error.message, "no /checkpoint" );

	FILE* text = fopen( path, "w" );
	fputs( "[system]\nradius = 3\n", text );
	fclose( text );
	assert_int_equal( rb_checkpoint_read_config( path, &config, &error ), RB_ERR_INPUT );
	assert_contains( error.message, "not an HDF5 file" );
	assert_int_equal( rb_checkpoint_read_config( "/nonexistent/run.h5", &config, &error ), RB_ERR_INPUT );
	assert_contains( error.message, "cannot open" );
	assert_null( config );
}

// A file renamed over the output (e.g. by mv) or its removal takes the
// frames away: the writer must see it, and must not see it while the path is its own.
static void a_replaced_or_removed_output_is_lost( void** state )
{
	(void)state;
	char other[128];
	snprintf( other, sizeof( other ), "%s.other", path );
	for ( int removed = 0; removed < 2; ++removed )
	{
		rbParticles particles;
		rbError error;
		rbOutput* output = NULL;
		unlink( path ); // the file of the pass before: a new run does not replace it
		assert_int_equal( create_run( path, &particles, &output, &error ), RB_OK );
		assert_false( rb_output_lost( output ) );
		if ( removed )
		{
			assert_int_equal( unlink( path ), 0 );
		}
		else
		{
			FILE* file = fopen( other, "w" );
			assert_non_null( file );
			fclose( file );
			assert_int_equal( rename( other, path ), 0 );
		}
		assert_true( rb_output_lost( output ) );
		assert_int_equal( rb_output_close( output, false, "test", &error ), RB_OK );
		rb_particles_destroy( &particles );
	}
}

static void resume_out_of_memory_frees_what_it_allocated( void** state )
{
	(void)state;
	rbParticles written;
	write_run( 2, &written );
	rbOutput* output = NULL;
	rbParticles resumed;
	rbCheckpoint checkpoint;
	rbError error;
	fail_calloc_count = COUNT; // the particle arrays, allocated after the output's buffers
	rbStatus status = rb_output_resume( &output, path, "build-a", "checkout", &resumed, &checkpoint, &error );
	fail_calloc_count = 0;
	assert_int_equal( status, RB_ERR_RUNTIME );
	assert_contains( error.message, "out of memory for 7 particles" );
	assert_null( output );
	rb_particles_destroy( &written );
}

static void unwritable_path_is_a_runtime_error( void** state )
{
	(void)state;
	rbParticles particles;
	rbError error;
	rbOutput* output = NULL;
	assert_int_equal( create_run( "/nonexistent/dir/run.h5", &particles, &output, &error ), RB_ERR_RUNTIME );
	assert_contains( error.message,
					 "parameters: error: run.output: cannot create the HDF5 file (got \"/nonexistent/dir/run.h5\": No "
					 "such file or directory)" );
	assert_null( output );
	rb_particles_destroy( &particles );
}

static void read_text( const char* name, char* text, size_t capacity )
{
	FILE* file = fopen( name, "r" );
	assert_non_null( file );
	size_t length = fread( text, 1, capacity - 1, file );
	text[length] = '\0';
	fclose( file );
}

// A link planted at the temporary name the writer draws (a symbolic link, then a hard link, to
// a file of someone else's) is never followed: the writer draws another name, and the other
// file keeps its bytes. With every draw the same, it runs out of names and says so.
static void links_at_the_temporary_name_are_not_followed( void** state )
{
	(void)state;
	char victim[128], part[128];
	snprintf( victim, sizeof( victim ), "%s.victim", path );
	snprintf( part, sizeof( part ), "%s.AAAAAA.part", path );
	for ( int hard = 0; hard < 2; ++hard )
	{
		FILE* file = fopen( victim, "w" );
		fputs( "precious", file );
		fclose( file );
		assert_int_equal( hard ? link( victim, part ) : symlink( victim, part ), 0 );

		rbParticles particles;
		rbError error;
		rbOutput* output = NULL;
		repeat_random = true;
		rbStatus status = create_run( path, &particles, &output, &error );
		repeat_random = false;
		assert_int_equal( status, RB_ERR_RUNTIME );
		assert_contains( error.message, "run.output: cannot create the HDF5 file" );
		assert_contains( error.message, strerror( EEXIST ) );
		assert_null( output );
		assert_int_not_equal( access( path, F_OK ), 0 );
		rb_particles_destroy( &particles );

		// Only the first draw repeats: the second name is free.
		assert_int_equal( create_run( path, &particles, &output, &error ), RB_OK );
		assert_int_equal( rb_output_close( output, true, "completed", &error ), RB_OK );
		rb_particles_destroy( &particles );
		char text[32];
		read_text( victim, text, sizeof( text ) );
		assert_string_equal( text, "precious" );
		read_text( part, text, sizeof( text ) );
		assert_string_equal( text, "precious" );
		hid_t created = H5Fopen( path, H5F_ACC_RDONLY, H5P_DEFAULT );
		assert_true( created >= 0 );
		H5Fclose( created );
		unlink( part );
		unlink( victim );
		unlink( path );
	}
}

int main( void )
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_teardown( resume_restores_the_last_frame_exactly, remove_path ),
		cmocka_unit_test_teardown( resume_cuts_partial_frames, remove_path ),
		cmocka_unit_test_teardown( resumes_by_other_builds_are_recorded, remove_path ),
		cmocka_unit_test_teardown( resume_refuses_what_it_cannot_continue, remove_path ),
		cmocka_unit_test_teardown( a_replaced_or_removed_output_is_lost, remove_path ),
		cmocka_unit_test_teardown( resume_out_of_memory_frees_what_it_allocated, remove_path ),
		cmocka_unit_test( unwritable_path_is_a_runtime_error ),
		cmocka_unit_test_teardown( links_at_the_temporary_name_are_not_followed, remove_path ),
	};
	return cmocka_run_group_tests( tests, make_path, remove_path );
}
