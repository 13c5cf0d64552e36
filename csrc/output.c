// H5MD 1.1 trajectory writer: positions, velocities, observables and the resolved parameters,
// with the checkpoint kept at every frame (its group's layout and state are checkpoint.c's), and
// the reopening of an interrupted run from it. The layout, which raftan and MDAnalysis read,
// is specified in docs/output-format.md; the crash-safety argument is in output.h. The
// writer does not lock the file, so the run can be inspected while it goes.
#define _GNU_SOURCE // renameat2
#include "output.h"

#include "checkpoint_file.h"
#include "h5.h"

#include <assert.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#define RB_CHUNK_PARTICLES 32768
#define RB_CHUNK_FRAMES 64

// One frame's value of a series: a scalar, or three components of N values each (x, y and 0 for
// a position or velocity, xx, yy and xy for a virial); a NULL component is written as zeros.
typedef struct rbSeriesValue
{
	double scalar;
	const double* component[3];
	int count; // of each component: the file's particle count, or 0 where the run has none
} rbSeriesValue;

// What a frame's values are fetched from.
typedef struct rbFrame
{
	const rbParticles* particles;
	const rbObservables* observables;
} rbFrame;

typedef rbSeriesValue rbSeriesFetch( const rbFrame* frame );

// One time series of the file (docs/output-format.md#layout): group/name holds step (int64),
// time (float64) and value, one frame each, extendable along the frames.
typedef struct rbSeriesDef
{
	const char* group; // "particles/trajectory" or "observables"
	const char* name;
	const char* unit; // of value, natural units: documentation only, the file records no units
	int rank;		  // of one frame of value: 0, a float64 scalar; 2, N x 3 float32 (compressed if asked)
	bool stress;	  // only with run.stress: a file without it has none of the series' datasets
	rbSeriesFetch* fetch;
} rbSeriesDef;

static rbSeriesValue rb_series_components( const double* a, const double* b, const double* c, int count )
{
	return ( rbSeriesValue ){ .component = { a, b, c }, .count = count };
}

static rbSeriesValue rb_series_scalar( double value )
{
	return ( rbSeriesValue ){ .scalar = value };
}

// NULL (run.stress off) gives no components, which a stress series refuses.
static rbSeriesValue rb_series_virial( const rbVirial* virial )
{
	return virial != NULL ? rb_series_components( virial->xx, virial->yy, virial->xy, virial->count )
						  : ( rbSeriesValue ){ 0 };
}

static rbSeriesValue rb_series_position( const rbFrame* frame )
{
	return rb_series_components( frame->particles->x, frame->particles->y, NULL, frame->particles->count );
}

static rbSeriesValue rb_series_velocity( const rbFrame* frame )
{
	return rb_series_components( frame->particles->vx, frame->particles->vy, NULL, frame->particles->count );
}

static rbSeriesValue rb_series_front_radius( const rbFrame* frame )
{
	return rb_series_scalar( frame->observables->front_radius );
}

static rbSeriesValue rb_series_drag_coefficient( const rbFrame* frame )
{
	return rb_series_scalar( frame->observables->drag_coefficient );
}

static rbSeriesValue rb_series_max_overlap( const rbFrame* frame )
{
	return rb_series_scalar( frame->observables->max_overlap );
}

static rbSeriesValue rb_series_virial_contact( const rbFrame* frame )
{
	return rb_series_virial( frame->observables->contact_virial );
}

static rbSeriesValue rb_series_virial_attraction( const rbFrame* frame )
{
	return rb_series_virial( frame->observables->attraction_virial );
}

static rbSeriesValue rb_series_wall_force( const rbFrame* frame )
{
	return rb_series_scalar( frame->observables->wall_force );
}

// Every time series of the file, in the order each frame appends them; the layout creates them
// group by group in this order, so the file's objects come in the order they always have.
// A new observable is its field in rbObservables (output.h), a fetch function and a row here,
// and its line in docs/output-format.md.
static const rbSeriesDef rb_series_defs[] = {
	{ "particles/trajectory", "position", "d", 2, false, rb_series_position },
	{ "particles/trajectory", "velocity", "d/tau", 2, false, rb_series_velocity },
	{ "observables", "front_radius", "d", 0, false, rb_series_front_radius },
	{ "observables", "drag_coefficient", "k tau/d", 0, false, rb_series_drag_coefficient },
	{ "observables", "max_overlap", "d", 0, false, rb_series_max_overlap },
	{ "particles/trajectory", "virial_contact", "k d", 2, true, rb_series_virial_contact },
	{ "particles/trajectory", "virial_attraction", "k d", 2, true, rb_series_virial_attraction },
	{ "observables", "wall_force", "k", 0, true, rb_series_wall_force },
};

#define RB_SERIES_COUNT ( (int)( sizeof( rb_series_defs ) / sizeof( rb_series_defs[0] ) ) )

// The open datasets of one series: H5I_INVALID_HID while not open, and for good in a file that
// does not have the series (a stress series without run.stress).
typedef struct rbSeries
{
	hid_t step;
	hid_t time;
	hid_t value;
} rbSeries;

struct rbOutput
{
	hid_t file;
	int particle_count;
	long long frame_count;
	rbSeries series[RB_SERIES_COUNT]; // rb_series_defs's, by index
	rbCheckpointFile checkpoint;
	float* buffer; // N x 3 frame in float32
	char path[RB_PATH_CAPACITY];
	dev_t device; // of the file written, to tell at close whether path still names it
	ino_t inode;
};

// An extendable dataset of frames x shape, chunked and, for particle data if asked, compressed.
static hid_t rb_h5_series_dataset( hid_t group, const char* name, hid_t type, int rank, const hsize_t* shape,
								   bool compress )
{
	hsize_t dims[3] = { 0 }, max_dims[3] = { H5S_UNLIMITED }, chunk[3] = { RB_CHUNK_FRAMES };
	for ( int k = 0; k < rank; ++k )
	{
		dims[k + 1] = max_dims[k + 1] = chunk[k + 1] = shape[k];
	}
	if ( rank > 0 )
	{
		chunk[0] = 1;
		chunk[1] = shape[0] < RB_CHUNK_PARTICLES ? shape[0] : RB_CHUNK_PARTICLES;
	}
	hid_t space = H5Screate_simple( rank + 1, dims, max_dims );
	hid_t properties = H5Pcreate( H5P_DATASET_CREATE );
	H5Pset_chunk( properties, rank + 1, chunk );
	if ( rank > 0 && compress )
	{
		H5Pset_shuffle( properties );
		H5Pset_deflate( properties, 1 );
	}
	hid_t dataset = H5Dcreate2( group, name, type, space, H5P_DEFAULT, properties, H5P_DEFAULT );
	H5Pclose( properties );
	H5Sclose( space );
	return dataset;
}

// Creates def's group under parent with its step, time and value datasets, left open in series.
static int rb_output_create_series( hid_t parent, const rbSeriesDef* def, int particle_count, bool compress,
									rbSeries* series )
{
	assert( def->rank == 0 || def->rank == 2 );
	hid_t group = rb_h5_group( parent, def->name );
	if ( group < 0 )
	{
		return -1;
	}
	hsize_t shape[2] = { (hsize_t)particle_count, 3 };
	hid_t value_type = def->rank > 0 ? H5T_IEEE_F32LE : H5T_IEEE_F64LE;
	series->step = rb_h5_series_dataset( group, "step", H5T_NATIVE_LLONG, 0, NULL, false );
	series->time = rb_h5_series_dataset( group, "time", H5T_NATIVE_DOUBLE, 0, NULL, false );
	series->value = rb_h5_series_dataset( group, "value", value_type, def->rank, shape, compress );
	H5Gclose( group );
	return series->step < 0 || series->time < 0 || series->value < 0 ? -1 : 0;
}

// The series of the table in group_path (open as parent) that this run writes, in the table's
// order; stops at the first failure.
static int rb_output_create_group( rbOutput* output, hid_t parent, const char* group_path, const rbParams* params )
{
	for ( int s = 0; s < RB_SERIES_COUNT; ++s )
	{
		const rbSeriesDef* def = rb_series_defs + s;
		if ( strcmp( def->group, group_path ) != 0 || ( def->stress && params->stress == false ) )
		{
			continue;
		}
		if ( rb_output_create_series( parent, def, output->particle_count, params->compress, output->series + s ) < 0 )
		{
			return -1;
		}
	}
	return 0;
}

// Opens every series the file has, by name (after the layout and on resume): a file written
// without run.stress has none of the stress series (their parent groups exist).
static int rb_output_open_series( rbOutput* output )
{
	int failed = 0;
	for ( int s = 0; s < RB_SERIES_COUNT; ++s )
	{
		const rbSeriesDef* def = rb_series_defs + s;
		rbSeries* series = output->series + s;
		char path[128];
		snprintf( path, sizeof( path ), "%s/%s", def->group, def->name );
		if ( def->stress && H5Lexists( output->file, path, H5P_DEFAULT ) <= 0 )
		{
			continue;
		}
		hid_t group = H5Gopen2( output->file, path, H5P_DEFAULT );
		series->step = H5Dopen2( group, "step", H5P_DEFAULT );
		series->time = H5Dopen2( group, "time", H5P_DEFAULT );
		series->value = H5Dopen2( group, "value", H5P_DEFAULT );
		failed |= group < 0 || series->step < 0 || series->time < 0 || series->value < 0;
		H5Gclose( group );
	}
	return failed ? -1 : 0;
}

static void rb_output_close_series( rbOutput* output )
{
	for ( int s = 0; s < RB_SERIES_COUNT; ++s )
	{
		rbSeries* series = output->series + s;
		H5Dclose( series->step );
		H5Dclose( series->time );
		H5Dclose( series->value );
		series->step = series->time = series->value = H5I_INVALID_HID;
	}
}

// Cuts every series the file has back to frame_count frames: those past the last complete frame
// may be partly written (a writer killed between extending the datasets and counting the frame).
static herr_t rb_output_cut_series( rbOutput* output, long long frame_count )
{
	herr_t status = 0;
	for ( int s = 0; s < RB_SERIES_COUNT; ++s )
	{
		rbSeries* series = output->series + s;
		if ( series->value < 0 )
		{
			continue; // a stress series of a run without run.stress
		}
		hsize_t dims[3] = { (hsize_t)frame_count, (hsize_t)output->particle_count, 3 };
		status |= H5Dset_extent( series->step, dims );
		status |= H5Dset_extent( series->time, dims );
		status |= H5Dset_extent( series->value, dims );
	}
	return status;
}

static herr_t rb_output_static( hid_t group, const char* name, int count, const double* values )
{
	hsize_t dims[1] = { (hsize_t)count };
	hid_t space = H5Screate_simple( 1, dims, NULL );
	hid_t dataset = H5Dcreate2( group, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT );
	herr_t status = dataset < 0 ? -1 : H5Dwrite( dataset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values );
	H5Dclose( dataset );
	H5Sclose( space );
	return status;
}

static int rb_output_h5md( hid_t file, const char* version )
{
	hid_t h5md = rb_h5_group( file, "h5md" );
	hsize_t two = 2;
	int h5md_version[2] = { 1, 1 };
	hid_t space = H5Screate_simple( 1, &two, NULL );
	hid_t attribute = H5Acreate2( h5md, "version", H5T_STD_I32LE, space, H5P_DEFAULT, H5P_DEFAULT );
	herr_t status = H5Awrite( attribute, H5T_NATIVE_INT, h5md_version );
	H5Aclose( attribute );
	H5Sclose( space );
	hid_t author = rb_h5_group( h5md, "author" );
	const char* user = getenv( "USER" );
	status |= rb_h5_string( author, "name", user != NULL && user[0] != '\0' ? user : "unknown" );
	H5Gclose( author );
	hid_t creator = rb_h5_group( h5md, "creator" );
	status |= rb_h5_string( creator, "name", "raftbox" );
	status |= rb_h5_string( creator, "version", version );
	H5Gclose( creator );
	H5Gclose( h5md );
	return status < 0 ? -1 : 0;
}

static int rb_output_box( hid_t trajectory )
{
	hid_t box = rb_h5_group( trajectory, "box" );
	long long dimension = 3;
	herr_t status = rb_h5_long( box, "dimension", dimension );
	const char* boundary[3] = { "none", "none", "none" };
	hsize_t three = 3;
	hid_t space = H5Screate_simple( 1, &three, NULL );
	hid_t type = rb_h5_string_type();
	hid_t attribute = H5Acreate2( box, "boundary", type, space, H5P_DEFAULT, H5P_DEFAULT );
	status |= H5Awrite( attribute, type, boundary );
	H5Aclose( attribute );
	H5Tclose( type );
	H5Sclose( space );
	H5Gclose( box );
	return status < 0 ? -1 : 0;
}

// One subgroup of group per INI section with one attribute per key, defaults included
// (rbParamInfo's table; docs/output-format.md#parameters).
static herr_t rb_output_parameter_keys( hid_t group, const rbParams* params )
{
	herr_t status = 0;
	int count = 0;
	const rbParamInfo* table = rb_params_table( &count );
	hid_t section = -1;
	const char* section_name = "";
	for ( int i = 0; i < count; ++i )
	{
		const rbParamInfo* key = table + i;
		if ( strcmp( key->section, section_name ) != 0 )
		{
			if ( section >= 0 )
			{
				H5Gclose( section );
			}
			section_name = key->section;
			section = rb_h5_group( group, section_name );
		}
		const char* field = (const char*)params + key->offset;
		switch ( key->type )
		{
			case RB_TYPE_DOUBLE:
				status |= rb_h5_double( section, key->key, *(const double*)field );
				break;
			case RB_TYPE_INT:
				status |= rb_h5_long( section, key->key, *(const int*)field );
				break;
			case RB_TYPE_SEED:
				status |= rb_h5_long( section, key->key, *(const long long*)field );
				break;
			case RB_TYPE_BOOL:
				status |= rb_h5_long( section, key->key, *(const bool*)field ? 1 : 0 );
				break;
			case RB_TYPE_CHOICE:
			case RB_TYPE_ENGINE:
			case RB_TYPE_PATH:
				status |= rb_h5_string( section, key->key, field );
				break;
		}
	}
	if ( section >= 0 )
	{
		H5Gclose( section );
	}
	return status;
}

// With physical units given (units.d and units.dgamma), the SI factors of the natural units in
// the units subgroup the keys made.
static herr_t rb_output_units( hid_t group, const rbParams* params )
{
	herr_t status = 0;
	rbUnits units = rb_params_units( params );
	if ( units.defined )
	{
		hid_t unit_group = H5Gopen2( group, "units", H5P_DEFAULT );
		status |= rb_h5_double( unit_group, "length_m", units.length_m );
		status |= rb_h5_double( unit_group, "time_s", units.time_s );
		status |= rb_h5_double( unit_group, "force_N", units.force_N );
		status |= rb_h5_double( unit_group, "mass_kg", units.mass_kg );
		status |= rb_h5_double( unit_group, "velocity_m_per_s", units.velocity_m_per_s );
		H5Gclose( unit_group );
	}
	return status;
}

static int rb_output_parameters( hid_t file, const rbParams* params, const rbRunInfo* info, int particle_count )
{
	hid_t group = rb_h5_group( file, "parameters" );
	herr_t status = rb_h5_long( group, "dimension", 2 );
	status |= rb_h5_long( group, "seed", params->seed );
	status |= rb_h5_string( group, "engine", params->engine );
	status |= rb_h5_string( group, "raftbox_version", info->raftbox_version );
	status |= rb_h5_string( group, "raftbox_build", info->raftbox_build );
	status |= rb_h5_string( group, "raftbox_build_kind", info->raftbox_build_kind );
	status |= rb_h5_string( group, "box2d_version", info->box2d_version );
	status |= rb_h5_string( group, "engine_version", info->engine_version );
	status |= rb_h5_long( group, "particle_count", particle_count );
	status |= rb_h5_double( group, "t_start", info->t_start );
	status |= rb_h5_double( group, "t_end", info->t_end );
	status |= rb_h5_double( group, "dt", info->dt );
	status |= rb_h5_long( group, "step_count", info->step_count );
	status |= rb_h5_long( group, "thread_count", info->thread_count );
	status |= rb_h5_string( group, "command_line", info->command_line );

	char* config = NULL;
	size_t config_size = 0;
	FILE* stream = open_memstream( &config, &config_size );
	if ( stream != NULL )
	{
		rb_params_write_ini( params, stream, NULL );
		fclose( stream );
		status |= rb_h5_string( group, "config", config );
		free( config );
	}

	status |= rb_output_parameter_keys( group, params );
	status |= rb_output_units( group, params );
	H5Gclose( group );
	return status < 0 ? -1 : 0;
}

// Closes every handle that is open and frees output and its buffers.
static void rb_output_free( rbOutput* output )
{
	rb_output_close_series( output );
	rb_checkpoint_close( &output->checkpoint );
	if ( output->file >= 0 )
	{
		H5Fclose( output->file );
	}
	free( output->buffer );
	free( output );
}

// With every handle invalid and the buffers for particle_count particles; NULL out of memory.
static rbOutput* rb_output_alloc( const char* path, int particle_count )
{
	// HDF5 prints its own error stack; raftbox reports one line instead.
	H5Eset_auto2( H5E_DEFAULT, NULL, NULL );
	rbOutput* output = calloc( 1, sizeof( rbOutput ) );
	if ( output == NULL )
	{
		return NULL;
	}
	size_t count = particle_count > 0 ? (size_t)particle_count : 1;
	output->buffer = malloc( count * 3 * sizeof( float ) );
	int failed = rb_checkpoint_init( &output->checkpoint, particle_count );
	output->particle_count = particle_count;
	output->file = H5I_INVALID_HID;
	snprintf( output->path, sizeof( output->path ), "%s", path );
	for ( int s = 0; s < RB_SERIES_COUNT; ++s )
	{
		output->series[s].step = output->series[s].time = output->series[s].value = H5I_INVALID_HID;
	}
	if ( output->buffer == NULL || failed )
	{
		rb_output_free( output );
		return NULL;
	}
	return output;
}

// Opens every dataset and group the frames write, by name (after create and on resume).
static int rb_output_open_handles( rbOutput* output )
{
	int failed = rb_output_open_series( output ) < 0;
	failed |= rb_checkpoint_open( &output->checkpoint, output->file ) < 0;
	return failed ? -1 : 0;
}

// Records which file the writer holds open: another process may rename a file over path.
static int rb_output_identify( rbOutput* output )
{
	int* descriptor = NULL;
	struct stat info;
	if ( H5Fget_vfd_handle( output->file, H5P_DEFAULT, (void**)&descriptor ) < 0 || descriptor == NULL ||
		 fstat( *descriptor, &info ) != 0 )
	{
		return -1;
	}
	output->device = info.st_dev;
	output->inode = info.st_ino;
	return 0;
}

#define RB_PART_ATTEMPTS 100 // random names tried before giving up on the folder

// Creates PATH.XXXXXX.part (XXXXXX random) exclusively: O_EXCL fails on any existing name, a
// symbolic or hard link included, so no other file is ever opened, and no other run can pick
// the same name. Returns the descriptor (name in part) or -1 with errno set.
static int rb_output_open_part( const char* path, char* part, size_t capacity )
{
	static const char letters[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789";
	for ( int attempt = 0; attempt < RB_PART_ATTEMPTS; ++attempt )
	{
		unsigned char bytes[6];
		if ( getrandom( bytes, sizeof( bytes ), 0 ) != (ssize_t)sizeof( bytes ) )
		{
			return -1;
		}
		char suffix[sizeof( bytes ) + 1];
		for ( size_t k = 0; k < sizeof( bytes ); ++k )
		{
			suffix[k] = letters[bytes[k] % ( sizeof( letters ) - 1 )];
		}
		suffix[sizeof( bytes )] = '\0';
		snprintf( part, capacity, "%s.%s.part", path, suffix );
		int descriptor = open( part, O_RDWR | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666 );
		if ( descriptor >= 0 || errno != EEXIST )
		{
			return descriptor;
		}
	}
	errno = EEXIST;
	return -1;
}

// The static part of a new file; stops at the first failure, so that HDF5 is not asked to go on
// writing a file it has already failed to write.
static int rb_output_layout( rbOutput* output, const rbParams* params, const rbRunInfo* info,
							 const rbParticles* particles )
{
	int failed = rb_output_h5md( output->file, info->raftbox_version );
	hid_t particles_group = rb_h5_group( output->file, "particles" );
	hid_t trajectory = rb_h5_group( particles_group, "trajectory" );
	failed = failed || rb_output_box( trajectory );
	failed = failed || rb_output_create_group( output, trajectory, "particles/trajectory", params );
	failed = failed || rb_output_static( trajectory, "diameter", particles->count, particles->diameter ) < 0;
	failed = failed || rb_output_static( trajectory, "mass", particles->count, particles->mass ) < 0;
	H5Gclose( trajectory );
	H5Gclose( particles_group );
	hid_t observables = rb_h5_group( output->file, "observables" );
	failed = failed || rb_output_create_group( output, observables, "observables", params );
	H5Gclose( observables );
	failed = failed || rb_output_parameters( output->file, params, info, particles->count );
	failed = failed || rb_checkpoint_layout( output->file, particles->count );
	// Opened again by name, as a resume opens them: one path reads the layout back for both.
	rb_output_close_series( output );
	failed = failed || rb_output_open_handles( output );
	failed = failed || H5Fstart_swmr_write( output->file ) < 0;
	return failed || rb_output_identify( output );
}

// Locks the output's folder against other raftbox runs naming a file in it (flock(2), released
// when the descriptor is closed); -1 where the folder cannot be locked (e.g. NFS), where two
// runs replacing one file at the same moment are only told apart at close (rb_output_lost).
static int rb_output_lock_folder( const char* path )
{
	char folder[RB_PATH_CAPACITY] = ".";
	const char* slash = strrchr( path, '/' );
	if ( slash != NULL )
	{
		snprintf( folder, sizeof( folder ), "%.*s", slash == path ? 1 : (int)( slash - path ), path );
	}
	int descriptor = open( folder, O_RDONLY | O_DIRECTORY | O_CLOEXEC );
	if ( descriptor >= 0 && flock( descriptor, LOCK_EX ) != 0 )
	{
		close( descriptor );
		descriptor = -1;
	}
	return descriptor;
}

// Names the new file path. Without replace, only if path does not exist, atomically (two runs
// started on one new path: the first wins). With replace, only if path is not a file a live
// raftbox writes, checked under the folder's lock, which every raftbox naming a file holds.
static rbStatus rb_output_publish( const char* part, const char* path, bool replace, const rbParams* params,
								   const char* where, rbError* error )
{
	int folder = rb_output_lock_folder( path );
	rbStatus status = RB_OK;
	int result = 0;
	if ( replace )
	{
		status = rb_checkpoint_check_replace( path, error );
		result = status == RB_OK ? rename( part, path ) : 0;
	}
	else
	{
		result = renameat2( AT_FDCWD, part, AT_FDCWD, path, RENAME_NOREPLACE );
		if ( result != 0 && errno == EINVAL )
		{
			// A file system without RENAME_NOREPLACE: link(2) fails as well on an existing path.
			result = link( part, path );
			result = result == 0 ? unlink( part ) : result;
		}
	}
	int cause = errno;
	if ( folder >= 0 )
	{
		close( folder );
	}
	if ( status != RB_OK )
	{
		rb_params_blame( params, "run.output", error );
		return status;
	}
	if ( result != 0 && cause == EEXIST )
	{
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: run.output: the file exists, made by another run while this one set up "
							 "(got \"%s\"; use --force to replace it, or -o another path)",
							 where, path );
	}
	if ( result != 0 )
	{
		return rb_error_set( error, RB_ERR_RUNTIME, "%s: error: run.output: cannot name the new file %s (got \"%s\": %s)",
							 where, part, path, strerror( cause ) );
	}
	return RB_OK;
}

rbStatus rb_output_create( rbOutput** out, const char* path, bool replace, const rbParams* params,
						   const rbRunInfo* info, const rbParticles* particles, rbError* error )
{
	char where[RB_PATH_CAPACITY + 16];
	rb_params_where( params, "run.output", where, sizeof( where ) );
	rbOutput* output = rb_output_alloc( path, particles->count );
	if ( output == NULL )
	{
		return rb_error_set( error, RB_ERR_RUNTIME, "%s: error: out of memory for the output buffer", path );
	}
	char part[RB_PATH_CAPACITY + 16];
	int descriptor = rb_output_open_part( path, part, sizeof( part ) );
	if ( descriptor < 0 )
	{
		int cause = errno;
		rb_output_free( output );
		return rb_error_set( error, RB_ERR_RUNTIME, "%s: error: run.output: cannot create the HDF5 file (got \"%s\": %s)",
							 where, path, strerror( cause ) );
	}
	// HDF5 opens the file by name: through /proc/self/fd that name is the file just created,
	// whatever path names by then.
	char name[64];
	snprintf( name, sizeof( name ), "/proc/self/fd/%d", descriptor );
	hid_t access = rb_h5_access( false );
	errno = 0;
	output->file = H5Fcreate( name, H5F_ACC_TRUNC, H5P_DEFAULT, access );
	int cause = errno;
	H5Pclose( access );
	close( descriptor );
	errno = 0; // HDF5 reports no cause; a failing write(2) leaves it in errno
	int failed = output->file < 0 || rb_output_layout( output, params, info, particles );
	cause = output->file < 0 ? cause : errno;
	rbStatus status = RB_OK;
	if ( failed )
	{
		status = rb_error_set( error, RB_ERR_RUNTIME, "%s: error: cannot write the H5MD layout (%s)", path,
							   cause != 0 ? strerror( cause ) : "disk full?" );
	}
	else
	{
		status = rb_output_publish( part, path, replace, params, where, error );
	}
	if ( status != RB_OK )
	{
		rb_output_free( output );
		unlink( part );
		return status;
	}
	*out = output;
	return RB_OK;
}

// Grows dataset by one frame and writes data (a frame of rank 0 or N x 3) into it.
static herr_t rb_output_append( hid_t dataset, hid_t memory_type, long long frame, int rank, int particle_count,
								const void* data )
{
	hsize_t dims[3] = { (hsize_t)frame + 1, (hsize_t)particle_count, 3 };
	if ( H5Dset_extent( dataset, dims ) < 0 )
	{
		return -1;
	}
	hid_t file_space = H5Dget_space( dataset );
	hsize_t start[3] = { (hsize_t)frame, 0, 0 };
	hsize_t count[3] = { 1, (hsize_t)particle_count, 3 };
	H5Sselect_hyperslab( file_space, H5S_SELECT_SET, start, NULL, count, NULL );
	hid_t memory_space = H5Screate_simple( rank + 1, count, NULL );
	herr_t status = H5Dwrite( dataset, memory_type, memory_space, file_space, H5P_DEFAULT, data );
	H5Sclose( memory_space );
	H5Sclose( file_space );
	return status;
}

// Appends frame's value of def to dataset: N x 3 through the float32 buffer, or one float64.
static herr_t rb_output_append_value( rbOutput* output, const rbSeriesDef* def, hid_t dataset, long long frame,
									  const rbSeriesValue* value )
{
	int count = output->particle_count;
	if ( def->rank == 0 )
	{
		return rb_output_append( dataset, H5T_NATIVE_DOUBLE, frame, 0, count, &value->scalar );
	}
	assert( value->count == count );
	for ( int i = 0; i < count; ++i )
	{
		for ( int k = 0; k < 3; ++k )
		{
			output->buffer[3 * i + k] = value->component[k] != NULL ? (float)value->component[k][i] : 0.0f;
		}
	}
	return rb_output_append( dataset, H5T_NATIVE_FLOAT, frame, 2, count, output->buffer );
}

rbStatus rb_output_write_frame( rbOutput* output, long long step, double time, const rbParticles* particles,
								const rbObservables* observables, rbError* error )
{
	assert( particles->count == output->particle_count );
	long long frame = output->frame_count;
	const rbFrame frame_data = { particles, observables };
	herr_t status = 0;
	errno = 0; // HDF5 reports no cause; the failing write(2) leaves it in errno
	for ( int s = 0; s < RB_SERIES_COUNT; ++s )
	{
		const rbSeriesDef* def = rb_series_defs + s;
		const rbSeries* series = output->series + s;
		if ( series->value < 0 )
		{
			assert( def->stress ); // every other series is in every file that opened
			continue;			   // not in this file (run.stress off)
		}
		rbSeriesValue value = def->fetch( &frame_data );
		if ( def->rank > 0 && value.count != output->particle_count )
		{
			assert( def->stress ); // positions and velocities are the particles', of the file's count
			return rb_error_set( error, RB_ERR_RUNTIME,
								 "%s: error: frame %lld: the file has stress series but the run computes no stress "
								 "(run.stress in its config?)",
								 output->path, frame );
		}
		status |= rb_output_append_value( output, def, series->value, frame, &value );
		status |= rb_output_append( series->step, H5T_NATIVE_LLONG, frame, 0, output->particle_count, &step );
		status |= rb_output_append( series->time, H5T_NATIVE_DOUBLE, frame, 0, output->particle_count, &time );
	}
	status |= rb_checkpoint_write_state( &output->checkpoint, frame, step, time, particles );
	// Only once the frame and its state are on disk does the frame count as complete.
	status |= H5Fflush( output->file, H5F_SCOPE_GLOBAL );
	if ( status >= 0 )
	{
		status |= rb_checkpoint_count_frames( &output->checkpoint, frame + 1 );
		status |= H5Fflush( output->file, H5F_SCOPE_GLOBAL );
	}
	if ( status < 0 )
	{
		return rb_error_set( error, RB_ERR_RUNTIME, "%s: error: cannot write frame %lld (%s)", output->path, frame,
							 errno != 0 ? strerror( errno ) : "disk full?" );
	}
	output->frame_count += 1;
	return RB_OK;
}

// A run resumed by another build than the one that wrote it says so in /parameters@<name>
// (raftbox_build, the commit; raftbox_build_kind, checkout or wheel): "A, resumed by B" (a file
// from before the attribute gets "unknown, resumed by B"). Resumes by the build named last change
// nothing.
static herr_t rb_output_record_build( hid_t file, const char* name, const char* build )
{
	hid_t parameters = H5Gopen2( file, "parameters", H5P_DEFAULT );
	hid_t type = rb_h5_string_type();
	char* recorded = NULL;
	herr_t status = 0;
	if ( H5Aexists( parameters, name ) > 0 )
	{
		hid_t attribute = H5Aopen( parameters, name, H5P_DEFAULT );
		status = H5Aread( attribute, type, &recorded );
		H5Aclose( attribute );
	}
	const char* history = recorded != NULL ? recorded : "unknown";
	const char* last = strrchr( history, ' ' );
	last = last != NULL ? last + 1 : history;
	if ( status >= 0 && strcmp( last, build ) != 0 )
	{
		size_t size = strlen( history ) + strlen( ", resumed by " ) + strlen( build ) + 1;
		char* updated = malloc( size );
		if ( updated == NULL )
		{
			status = -1;
		}
		else
		{
			snprintf( updated, size, "%s, resumed by %s", history, build );
			if ( recorded != NULL )
			{
				status = H5Adelete( parameters, name );
			}
			status |= rb_h5_string( parameters, name, updated );
			free( updated );
		}
	}
	H5free_memory( recorded );
	H5Tclose( type );
	H5Gclose( parameters );
	return status;
}

// Opens the interrupted run at path for writing, reads its schedule into checkpoint and makes an
// output and a state for its particles.
static rbStatus rb_output_reopen( rbOutput** out, const char* path, rbParticles* state, rbCheckpoint* checkpoint,
								  rbError* error )
{
	hid_t access = rb_h5_access( true );
	hid_t file = H5Fopen( path, H5F_ACC_RDWR, access );
	H5Pclose( access );
	if ( file < 0 )
	{
		return rb_error_set( error, RB_ERR_RUNTIME, "%s: error: --resume: cannot open the trajectory for writing",
							 path );
	}
	long long particle_count = 0;
	hid_t parameters = H5Gopen2( file, "parameters", H5P_DEFAULT );
	herr_t status = rb_h5_read_long( parameters, "particle_count", &particle_count );
	status |= rb_h5_read_double( parameters, "t_start", &checkpoint->t_start );
	status |= rb_h5_read_double( parameters, "dt", &checkpoint->dt );
	status |= rb_h5_read_long( parameters, "step_count", &checkpoint->step_count );
	H5Gclose( parameters );
	if ( status < 0 || particle_count < 1 || particle_count > 0x7fffffff )
	{
		H5Fclose( file );
		return rb_error_set( error, RB_ERR_INPUT, "%s: error: --resume: /parameters lacks the run's schedule", path );
	}
	rbOutput* output = rb_output_alloc( path, (int)particle_count );
	if ( output == NULL || rb_particles_create( state, (int)particle_count, error ) != RB_OK )
	{
		H5Fclose( file );
		if ( output != NULL )
		{
			rb_output_free( output );
		}
		return rb_error_set( error, RB_ERR_RUNTIME, "%s: error: out of memory for %lld particles", path,
							 particle_count );
	}
	output->file = file;
	*out = output;
	return RB_OK;
}

// The state of the last complete frame into state (with the file's diameters and masses), and
// where it stands into checkpoint; refuses a state no engine can take. Writes nothing.
static rbStatus rb_output_read_resume_state( rbOutput* output, const char* path, rbParticles* state,
											 rbCheckpoint* checkpoint, rbError* error )
{
	if ( rb_output_open_handles( output ) < 0 )
	{
		return rb_error_set( error, RB_ERR_INPUT, "%s: error: --resume: the checkpoint is incomplete", path );
	}
	rbStatus result = rb_checkpoint_read_frames( &output->checkpoint, path, checkpoint, error );
	if ( result != RB_OK )
	{
		return result;
	}
	long long frame = checkpoint->frame_count - 1;
	hid_t trajectory = H5Gopen2( output->file, "particles/trajectory", H5P_DEFAULT );
	herr_t status = rb_h5_read_dataset( trajectory, "diameter", H5T_NATIVE_DOUBLE, state->count, state->diameter );
	status |= rb_h5_read_dataset( trajectory, "mass", H5T_NATIVE_DOUBLE, state->count, state->mass );
	H5Gclose( trajectory );
	status |= rb_checkpoint_read_state( &output->checkpoint, frame, state, checkpoint );
	if ( status < 0 )
	{
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: --resume: cannot read the state of frame %lld from /checkpoint", path, frame );
	}
	return rb_checkpoint_check_state( state, path, frame, error );
}

// Takes the file over from its interrupted writer: every series cut back to the complete frames
// (those past them may be partly written), the checkpoint claimed, the resuming build recorded
// and SWMR writing started.
static rbStatus rb_output_continue( rbOutput* output, const char* path, const char* build, const char* build_kind,
									long long frame_count, rbError* error )
{
	herr_t status = rb_output_cut_series( output, frame_count );
	status |= rb_checkpoint_claim( &output->checkpoint );
	status |= rb_output_record_build( output->file, "raftbox_build", build );
	status |= rb_output_record_build( output->file, "raftbox_build_kind", build_kind );
	status |= H5Fstart_swmr_write( output->file );
	status |= rb_output_identify( output );
	if ( status < 0 )
	{
		return rb_error_set( error, RB_ERR_RUNTIME, "%s: error: --resume: cannot prepare the file for writing", path );
	}
	output->frame_count = frame_count;
	return RB_OK;
}

rbStatus rb_output_resume( rbOutput** out, const char* path, const char* build, const char* build_kind,
						   rbParticles* state, rbCheckpoint* checkpoint, rbError* error )
{
	H5Eset_auto2( H5E_DEFAULT, NULL, NULL );
	memset( state, 0, sizeof( *state ) );
	rbOutput* output = NULL;
	rbStatus status = rb_output_reopen( &output, path, state, checkpoint, error );
	if ( status != RB_OK )
	{
		return status;
	}
	status = rb_output_read_resume_state( output, path, state, checkpoint, error );
	status = status == RB_OK ? rb_output_continue( output, path, build, build_kind, checkpoint->frame_count, error ) : status;
	if ( status != RB_OK )
	{
		rb_output_free( output );
		rb_particles_destroy( state );
		return status;
	}
	*out = output;
	return RB_OK;
}

bool rb_output_lost( const rbOutput* output )
{
	struct stat info;
	return stat( output->path, &info ) != 0 || info.st_dev != output->device || info.st_ino != output->inode;
}

rbStatus rb_output_close( rbOutput* output, bool completed, const char* stop_reason, rbError* error )
{
	herr_t status = rb_checkpoint_update_reason( &output->checkpoint, stop_reason );
	status |= H5Fflush( output->file, H5F_SCOPE_GLOBAL );
	// completed goes last: a file that says 1 has everything before it on disk.
	if ( completed && status >= 0 )
	{
		status |= rb_checkpoint_complete( &output->checkpoint );
		status |= H5Fflush( output->file, H5F_SCOPE_GLOBAL );
	}
	char path[RB_PATH_CAPACITY];
	snprintf( path, sizeof( path ), "%s", output->path );
	hid_t file = output->file;
	output->file = H5I_INVALID_HID;
	rb_output_free( output );
	status |= H5Fclose( file );
	if ( status < 0 )
	{
		return rb_error_set( error, RB_ERR_RUNTIME, "%s: error: cannot finish the HDF5 file (disk full?)", path );
	}
	return RB_OK;
}
