// The checkpoint of a trajectory (checkpoint.h): the /checkpoint group's layout, the full state
// of the last two frames as the writer keeps and reads it back (checkpoint_file.h), who writes
// the file, and the checks made before a file is written: --force and --resume.
#include "checkpoint_file.h"

#include "h5.h"

#include <assert.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define RB_REASON_CAPACITY 256 // fixed-length stop_reason: rewritten in place under SWMR

static const char* const rb_state_names[RB_STATE_COUNT] = { "position", "velocity", "angle", "angular_velocity",
															 "flags" };

static hid_t rb_checkpoint_reason_type( void )
{
	hid_t type = H5Tcopy( H5T_C_S1 );
	H5Tset_size( type, RB_REASON_CAPACITY );
	H5Tset_strpad( type, H5T_STR_NULLTERM );
	return type;
}

static herr_t rb_checkpoint_write_reason( hid_t group, const char* reason )
{
	char text[RB_REASON_CAPACITY] = { 0 };
	snprintf( text, sizeof( text ), "%s", reason );
	hid_t type = rb_checkpoint_reason_type();
	herr_t status = rb_h5_update( group, "stop_reason", type, text );
	H5Tclose( type );
	return status;
}

// Who writes the file, so that --resume can refuse a run that is still going.
static herr_t rb_checkpoint_writer( hid_t checkpoint, bool create )
{
	char host[256] = "";
	gethostname( host, sizeof( host ) - 1 );
	char text[RB_REASON_CAPACITY] = { 0 };
	snprintf( text, sizeof( text ), "%s", host );
	hid_t type = rb_checkpoint_reason_type();
	herr_t status;
	if ( create )
	{
		status = rb_h5_long( checkpoint, "writer_pid", (long long)getpid() );
		status |= rb_h5_attribute( checkpoint, "writer_host", type, text );
	}
	else
	{
		status = rb_h5_update_long( checkpoint, "writer_pid", (long long)getpid() );
		status |= rb_h5_update( checkpoint, "writer_host", type, text );
	}
	H5Tclose( type );
	return status;
}

// A slot of a new file: no frame yet, and datasets for the state of particle_count particles.
static herr_t rb_checkpoint_layout_slot( hid_t checkpoint, int k, int particle_count )
{
	char name[16];
	snprintf( name, sizeof( name ), "slot%d", k );
	hid_t slot = rb_h5_group( checkpoint, name );
	herr_t status = rb_h5_long( slot, "frame", -1 );
	status |= rb_h5_long( slot, "step", -1 );
	status |= rb_h5_double( slot, "time", 0.0 );
	for ( int a = 0; a < RB_STATE_COUNT; ++a )
	{
		hsize_t dims[2] = { (hsize_t)particle_count, 2 };
		int rank = a <= RB_STATE_VELOCITY ? 2 : 1;
		hid_t type = a == RB_STATE_FLAGS ? H5T_STD_U8LE : H5T_IEEE_F64LE;
		hid_t space = H5Screate_simple( rank, dims, NULL );
		hid_t dataset = H5Dcreate2( slot, rb_state_names[a], type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT );
		status |= dataset < 0 ? -1 : 0;
		H5Dclose( dataset );
		H5Sclose( space );
	}
	H5Gclose( slot );
	return status;
}

int rb_checkpoint_layout( hid_t file, int particle_count )
{
	hid_t checkpoint = rb_h5_group( file, "checkpoint" );
	if ( checkpoint < 0 )
	{
		return -1;
	}
	herr_t status = rb_h5_long( checkpoint, "frames_complete", 0 );
	status |= rb_h5_long( checkpoint, "completed", 0 );
	status |= rb_h5_long( checkpoint, "resume_count", 0 );
	char reason[RB_REASON_CAPACITY] = "running";
	hid_t reason_type = rb_checkpoint_reason_type();
	status |= rb_h5_attribute( checkpoint, "stop_reason", reason_type, reason );
	H5Tclose( reason_type );
	status |= rb_checkpoint_writer( checkpoint, true );
	for ( int k = 0; k < RB_SLOT_COUNT; ++k )
	{
		status |= rb_checkpoint_layout_slot( checkpoint, k, particle_count );
	}
	H5Gclose( checkpoint );
	return status < 0 ? -1 : 0;
}

// Every handle invalid: what init leaves and close goes back to.
static void rb_checkpoint_invalidate( rbCheckpointFile* checkpoint )
{
	checkpoint->group = H5I_INVALID_HID;
	for ( int k = 0; k < RB_SLOT_COUNT; ++k )
	{
		checkpoint->slots[k] = H5I_INVALID_HID;
		for ( int a = 0; a < RB_STATE_COUNT; ++a )
		{
			checkpoint->state[k][a] = H5I_INVALID_HID;
		}
	}
}

int rb_checkpoint_init( rbCheckpointFile* checkpoint, int particle_count )
{
	rb_checkpoint_invalidate( checkpoint );
	checkpoint->particle_count = particle_count;
	size_t count = particle_count > 0 ? (size_t)particle_count : 1;
	checkpoint->pairs = malloc( count * 2 * sizeof( double ) );
	return checkpoint->pairs == NULL ? -1 : 0;
}

int rb_checkpoint_open( rbCheckpointFile* checkpoint, hid_t file )
{
	assert( checkpoint->group < 0 ); // opened once, after rb_checkpoint_init
	checkpoint->group = H5Gopen2( file, "checkpoint", H5P_DEFAULT );
	int failed = checkpoint->group < 0;
	for ( int k = 0; k < RB_SLOT_COUNT && failed == 0; ++k )
	{
		char name[16];
		snprintf( name, sizeof( name ), "slot%d", k );
		checkpoint->slots[k] = H5Gopen2( checkpoint->group, name, H5P_DEFAULT );
		failed |= checkpoint->slots[k] < 0;
		for ( int a = 0; a < RB_STATE_COUNT && failed == 0; ++a )
		{
			checkpoint->state[k][a] = H5Dopen2( checkpoint->slots[k], rb_state_names[a], H5P_DEFAULT );
			failed |= checkpoint->state[k][a] < 0;
		}
	}
	return failed ? -1 : 0;
}

void rb_checkpoint_close( rbCheckpointFile* checkpoint )
{
	for ( int k = 0; k < RB_SLOT_COUNT; ++k )
	{
		for ( int a = 0; a < RB_STATE_COUNT; ++a )
		{
			H5Dclose( checkpoint->state[k][a] );
		}
		H5Gclose( checkpoint->slots[k] );
	}
	H5Gclose( checkpoint->group );
	free( checkpoint->pairs );
	checkpoint->pairs = NULL;
	rb_checkpoint_invalidate( checkpoint );
}

herr_t rb_checkpoint_write_state( rbCheckpointFile* checkpoint, long long frame, long long step, double time,
								  const rbParticles* particles )
{
	assert( particles->count == checkpoint->particle_count );
	int slot = (int)( frame % RB_SLOT_COUNT );
	const hid_t* state = checkpoint->state[slot];
	herr_t status = 0;
	for ( int a = 0; a <= RB_STATE_VELOCITY; ++a )
	{
		const double* first = a == RB_STATE_POSITION ? particles->x : particles->vx;
		const double* second = a == RB_STATE_POSITION ? particles->y : particles->vy;
		for ( int i = 0; i < particles->count; ++i )
		{
			checkpoint->pairs[2 * i + 0] = first[i];
			checkpoint->pairs[2 * i + 1] = second[i];
		}
		status |= H5Dwrite( state[a], H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, checkpoint->pairs );
	}
	status |= H5Dwrite( state[RB_STATE_ANGLE], H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, particles->angle );
	status |= H5Dwrite( state[RB_STATE_ANGULAR_VELOCITY], H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT,
						particles->angular_velocity );
	status |= H5Dwrite( state[RB_STATE_FLAGS], H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, particles->flags );
	status |= rb_h5_update_long( checkpoint->slots[slot], "frame", frame );
	status |= rb_h5_update_long( checkpoint->slots[slot], "step", step );
	status |= rb_h5_update( checkpoint->slots[slot], "time", H5T_NATIVE_DOUBLE, &time );
	return status;
}

herr_t rb_checkpoint_count_frames( rbCheckpointFile* checkpoint, long long frame_count )
{
	return rb_h5_update_long( checkpoint->group, "frames_complete", frame_count );
}

herr_t rb_checkpoint_update_reason( rbCheckpointFile* checkpoint, const char* reason )
{
	return rb_checkpoint_write_reason( checkpoint->group, reason );
}

herr_t rb_checkpoint_complete( rbCheckpointFile* checkpoint )
{
	return rb_h5_update_long( checkpoint->group, "completed", 1 );
}

rbStatus rb_checkpoint_read_frames( rbCheckpointFile* checkpoint, const char* path, rbCheckpoint* where,
									rbError* error )
{
	if ( rb_h5_read_long( checkpoint->group, "frames_complete", &where->frame_count ) < 0 )
	{
		return rb_error_set( error, RB_ERR_INPUT, "%s: error: --resume: the checkpoint is incomplete", path );
	}
	if ( where->frame_count < 1 )
	{
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: --resume: no complete frame to resume from (run it again with --force)",
							 path );
	}
	return RB_OK;
}

herr_t rb_checkpoint_read_state( rbCheckpointFile* checkpoint, long long frame, rbParticles* state,
								 rbCheckpoint* where )
{
	assert( state->count == checkpoint->particle_count );
	hid_t slot = checkpoint->slots[frame % RB_SLOT_COUNT];
	long long stored_frame = -1;
	herr_t status = rb_h5_read_long( slot, "frame", &stored_frame );
	status |= rb_h5_read_long( slot, "step", &where->step );
	status |= rb_h5_read_double( slot, "time", &where->time );
	if ( status < 0 || stored_frame != frame )
	{
		return -1;
	}
	int count = state->count;
	for ( int a = 0; a <= RB_STATE_VELOCITY; ++a )
	{
		status |= rb_h5_read_dataset( slot, rb_state_names[a], H5T_NATIVE_DOUBLE, 2LL * count, checkpoint->pairs );
		double* first = a == RB_STATE_POSITION ? state->x : state->vx;
		double* second = a == RB_STATE_POSITION ? state->y : state->vy;
		for ( int i = 0; i < count; ++i )
		{
			first[i] = checkpoint->pairs[2 * i + 0];
			second[i] = checkpoint->pairs[2 * i + 1];
		}
	}
	status |= rb_h5_read_dataset( slot, "angle", H5T_NATIVE_DOUBLE, count, state->angle );
	status |= rb_h5_read_dataset( slot, "angular_velocity", H5T_NATIVE_DOUBLE, count, state->angular_velocity );
	status |= rb_h5_read_dataset( slot, "flags", H5T_NATIVE_UINT8, count, state->flags );
	return status;
}

// The first particle of state with a value no engine can take (a non-finite position, velocity,
// angle or angular velocity, a diameter or mass not finite and positive), -1 if none; *what
// names the value and *value is it.
static int rb_checkpoint_bad_particle( const rbParticles* state, const char** what, double* value )
{
	for ( int i = 0; i < state->count; ++i )
	{
		const double values[] = { state->x[i],	   state->y[i],		state->vx[i],	state->vy[i], state->angle[i],
								  state->angular_velocity[i], state->diameter[i], state->mass[i] };
		static const char* const names[] = { "x", "y", "vx", "vy", "angle", "angular_velocity", "diameter", "mass" };
		for ( int k = 0; k < 8; ++k )
		{
			if ( isfinite( values[k] ) == false || ( k >= 6 && values[k] <= 0.0 ) )
			{
				*what = names[k];
				*value = values[k];
				return i;
			}
		}
	}
	return -1;
}

rbStatus rb_checkpoint_check_state( const rbParticles* state, const char* path, long long frame, rbError* error )
{
	const char* what = NULL;
	double value = 0.0;
	int bad = rb_checkpoint_bad_particle( state, &what, &value );
	if ( bad >= 0 )
	{
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: --resume: the state of frame %lld is corrupt (got %s = %g for particle %d, "
							 "expected a finite%s value)",
							 path, frame, what, value, bad,
							 strcmp( what, "diameter" ) == 0 || strcmp( what, "mass" ) == 0 ? " positive" : "" );
	}
	return RB_OK;
}

herr_t rb_checkpoint_claim( rbCheckpointFile* checkpoint )
{
	long long resume_count = 0;
	herr_t status = rb_h5_read_long( checkpoint->group, "resume_count", &resume_count );
	status |= rb_h5_update_long( checkpoint->group, "resume_count", resume_count + 1 );
	status |= rb_checkpoint_write_reason( checkpoint->group, "running" );
	status |= rb_checkpoint_writer( checkpoint->group, false );
	return status;
}

// Opens a trajectory to read, whatever state its writer left it in: SWMR read for a file being
// written or killed, plain read for one closed, and clearing a killed non-SWMR writer's mark.
static hid_t rb_checkpoint_open_read( const char* path )
{
	hid_t access = H5Pcreate( H5P_FILE_ACCESS );
	H5Pset_file_locking( access, false, true );
	hid_t file = H5Fopen( path, H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, access );
	if ( file < 0 )
	{
		file = H5Fopen( path, H5F_ACC_RDONLY, access );
	}
	H5Pclose( access );
	if ( file < 0 && H5Fis_hdf5( path ) > 0 )
	{
		access = rb_h5_access( true );
		file = H5Fopen( path, H5F_ACC_RDWR, access );
		H5Pclose( access );
	}
	return file;
}

// Is the process that wrote the file still running here? Its pid and host are in /checkpoint;
// a live process of that pid on this host that is a raftbox is taken for it.
static bool rb_checkpoint_writer_alive( hid_t checkpoint, long long* writer )
{
	long long pid = 0;
	char host[RB_REASON_CAPACITY] = "", here[256] = "";
	hid_t type = rb_checkpoint_reason_type();
	hid_t attribute = H5Aopen( checkpoint, "writer_host", H5P_DEFAULT );
	herr_t status = attribute < 0 ? -1 : H5Aread( attribute, type, host );
	H5Aclose( attribute );
	H5Tclose( type );
	status |= rb_h5_read_long( checkpoint, "writer_pid", &pid );
	gethostname( here, sizeof( here ) - 1 );
	if ( status < 0 || strcmp( host, here ) != 0 || pid <= 0 || pid == (long long)getpid() ||
		 ( kill( (pid_t)pid, 0 ) != 0 && errno != EPERM ) )
	{
		return false;
	}
	*writer = pid;
	char link[64], exe[RB_PATH_CAPACITY];
	snprintf( link, sizeof( link ), "/proc/%lld/exe", pid );
	ssize_t length = readlink( link, exe, sizeof( exe ) - 1 );
	if ( length <= 0 )
	{
		// Alive but of another user: it may be a raftbox, and a wrong refusal loses nothing.
		return errno == EACCES;
	}
	exe[length] = '\0';
	const char* name = strrchr( exe, '/' );
	return strcmp( name != NULL ? name + 1 : exe, "raftbox" ) == 0;
}

rbStatus rb_checkpoint_check_replace( const char* path, rbError* error )
{
	H5Eset_auto2( H5E_DEFAULT, NULL, NULL );
	struct stat info;
	if ( stat( path, &info ) != 0 || S_ISREG( info.st_mode ) == false || H5Fis_hdf5( path ) <= 0 )
	{
		return RB_OK;
	}
	// Read access only: opening for writing would clear the live writer's SWMR mark.
	hid_t access = H5Pcreate( H5P_FILE_ACCESS );
	H5Pset_file_locking( access, false, true );
	hid_t file = H5Fopen( path, H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, access );
	H5Pclose( access );
	if ( file < 0 )
	{
		return RB_OK;
	}
	hid_t checkpoint = H5Gopen2( file, "checkpoint", H5P_DEFAULT );
	long long completed = 1, writer = 0;
	bool alive = checkpoint >= 0 && rb_h5_read_long( checkpoint, "completed", &completed ) >= 0 && completed == 0 &&
				 rb_checkpoint_writer_alive( checkpoint, &writer );
	H5Gclose( checkpoint );
	H5Fclose( file );
	if ( alive )
	{
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: run.output: raftbox (pid %lld) is writing this file (got \"%s\"; --force does "
							 "not replace a file in use: wait for it, stop it, or -o another path)",
							 path, writer, path );
	}
	return RB_OK;
}

// /parameters@config into *config (malloc'ed).
static rbStatus rb_checkpoint_config_attribute( hid_t parameters, const char* path, char** config, rbError* error )
{
	rbStatus status = RB_OK;
	hid_t attribute = H5Aopen( parameters, "config", H5P_DEFAULT );
	hid_t type = rb_h5_string_type();
	char* text = NULL;
	if ( attribute < 0 || H5Aread( attribute, type, &text ) < 0 || text == NULL )
	{
		status = rb_error_set( error, RB_ERR_INPUT, "%s: error: --resume: /parameters has no config", path );
	}
	else
	{
		*config = strdup( text );
		H5free_memory( text );
	}
	H5Tclose( type );
	H5Aclose( attribute );
	return status;
}

rbStatus rb_checkpoint_read_config( const char* path, char** config, rbError* error )
{
	H5Eset_auto2( H5E_DEFAULT, NULL, NULL );
	*config = NULL;
	struct stat info;
	if ( stat( path, &info ) != 0 || access( path, R_OK ) != 0 )
	{
		return rb_error_set( error, RB_ERR_INPUT, "%s: error: --resume: cannot open the trajectory (%s)", path,
							 strerror( errno ) );
	}
	if ( S_ISREG( info.st_mode ) == false )
	{
		// HDF5 would wait in open(2) for a FIFO's writer.
		return rb_error_set( error, RB_ERR_INPUT, "%s: error: --resume: not a regular file (got %s)", path,
							 S_ISDIR( info.st_mode ) ? "a directory" : "a FIFO, socket or device" );
	}
	hid_t file = rb_checkpoint_open_read( path );
	if ( file < 0 )
	{
		return rb_error_set( error, RB_ERR_INPUT, "%s: error: --resume: not an HDF5 file raftbox can open", path );
	}
	rbStatus status = RB_OK;
	hid_t parameters = H5Gopen2( file, "parameters", H5P_DEFAULT );
	hid_t checkpoint = H5Gopen2( file, "checkpoint", H5P_DEFAULT );
	long long completed = 0, writer = 0;
	if ( parameters < 0 || checkpoint < 0 || rb_h5_read_long( checkpoint, "completed", &completed ) < 0 )
	{
		status = rb_error_set( error, RB_ERR_INPUT,
							   "%s: error: --resume: no /checkpoint (not a raftbox trajectory, or written by raftbox "
							   "before 0.2)",
							   path );
	}
	else if ( completed != 0 )
	{
		status = rb_error_set( error, RB_ERR_INPUT, "%s: error: --resume: the run completed; there is nothing to resume",
							   path );
	}
	else if ( rb_checkpoint_writer_alive( checkpoint, &writer ) )
	{
		status = rb_error_set( error, RB_ERR_INPUT, "%s: error: --resume: the raftbox that writes it is still running",
							   path );
	}
	else
	{
		status = rb_checkpoint_config_attribute( parameters, path, config, error );
	}
	H5Gclose( checkpoint );
	H5Gclose( parameters );
	H5Fclose( file );
	return status;
}

rbStatus rb_checkpoint_read_params( const char* path, rbParams* params, rbError* error )
{
	char* config = NULL;
	rbStatus status = rb_checkpoint_read_config( path, &config, error );
	if ( status == RB_OK )
	{
		char name[RB_PATH_CAPACITY];
		snprintf( name, sizeof( name ), "%s:/parameters/config", path );
		FILE* stream = fmemopen( config, strlen( config ), "r" );
		status = stream != NULL ? rb_params_load_stream( params, stream, name, error )
								: rb_error_set( error, RB_ERR_RUNTIME, "raftbox: error: out of memory" );
		if ( stream != NULL )
		{
			fclose( stream );
		}
	}
	free( config );
	return status;
}
