// Run configuration: defaults, the key table, INI parsing (inih) and validation.
#include "params.h"


#include <ini.h>

#include <assert.h>
#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

rbParams rb_params_default( void )
{
	// The paper's simulation: R_sys = 400 d, phi_init = 0.3, dgamma = 3 k/d.
	rbParams p = {
		.radius = 400.0,
		.phi_init = 0.3,
		.polydispersity = 0.2,
		.seed = 1,
		.mass = 1.0,
		.relax_time = 0.0,
		.wall_speed = 0.0,
		.eos_drag = 1.0,
		.phi_end = 0.9,
		.attraction = 1.0,
		.attraction_range = 0.1,
		.friction = 0.0,
		.attraction_law = "constant",
		.dgamma = 3.0,
		.K = 0.94,
		.phi_rcp = 0.84,
		.drag_region = "everywhere",
		.engine = "box2d",
		.dt = 0.0,
		.front_step = 0.07,
		.substep = 0.0125,
		.stop_time = 0.0,
		.stop_front_fraction = 0.78,
		.frames = 200,
		.frame_spacing = "log",
		.output = "out.h5",
		.compress = true,
		.stress = false,
		.sleep = true,
		.sleep_velocity = 0.05,
		.disable_resting = false,
		.stiffness = 5000.0,
		.damping = 40.0,
		.unit_d = 0.0,
		.unit_dgamma = 0.0,
		.unit_mu = 1.0e-3,
		.unit_rho = 1.0e3,
	};
	return p;
}

#define RB_FIELD( name ) offsetof( rbParams, name )

static const rbParamInfo rb_param_table[] = {
	{ "system", "radius", RB_TYPE_DOUBLE, RB_FIELD( radius ), 5.0, 1.0e5, false, NULL, "d",
	  "radius R_sys of the confining circular wall" },
	{ "system", "phi_init", RB_TYPE_DOUBLE, RB_FIELD( phi_init ), 0.0, 0.7, true, NULL, "-",
	  "initial areal packing fraction (sum of disk areas / pi R_sys^2)" },
	{ "system", "polydispersity", RB_TYPE_DOUBLE, RB_FIELD( polydispersity ), 0.0, 0.5, false, NULL, "d",
	  "diameters are uniform in [1 - p, 1 + p]" },
	{ "system", "seed", RB_TYPE_SEED, RB_FIELD( seed ), 0.0, 4294967295.0, false, NULL, "-",
	  "seed of the GSL generator (mt19937) for diameters and placement" },
	{ "system", "mass", RB_TYPE_DOUBLE, RB_FIELD( mass ), 1.0e-6, 1.0e6, false, NULL, "k tau^2/d",
	  "mean particle mass; each mass is proportional to its disk area (at least 1e-6: Box2D's float32, the "
	  "reference engine's dt ~ sqrt(mass))" },
	{ "system", "relax_time", RB_TYPE_DOUBLE, RB_FIELD( relax_time ), 0.0, 1.0e6, false, NULL, "tau",
	  "after overlap removal, the raft relaxes this long with the attraction on, fluid at rest, before the front "
	  "starts; 0 = none" },
	{ "forces", "attraction", RB_TYPE_DOUBLE, RB_FIELD( attraction ), 0.0, 1.0e3, false, NULL, "k",
	  "scale of the pair attraction: the force of the constant law (see attraction_law)" },
	{ "forces", "attraction_range", RB_TYPE_DOUBLE, RB_FIELD( attraction_range ), 0.0, 1.0, false, NULL, "d",
	  "surface gap below which the attraction acts (contact included)" },
	{ "forces", "friction", RB_TYPE_DOUBLE, RB_FIELD( friction ), 0.0, 2.0, false, NULL, "-",
	  "Coulomb friction between disks (box2d engine; the reference engine is frictionless)" },
	{ "forces", "attraction_law", RB_TYPE_CHOICE, RB_FIELD( attraction_law ), 0, 0, false, "constant|harmonic", "-",
	  "attraction against the gap g: constant = attraction; harmonic = 2 attraction (1 - g/range), the same work of "
	  "separation" },
	{ "surfactant", "dgamma", RB_TYPE_DOUBLE, RB_FIELD( dgamma ), 0.0, 1.0e3, true, NULL, "k/d",
	  "surface-tension contrast driving the spreading" },
	{ "surfactant", "K", RB_TYPE_DOUBLE, RB_FIELD( K ), 0.0, 10.0, true, NULL, "-",
	  "front law prefactor: R_s = K (dgamma^2/(mu rho))^(1/4) t^(3/4)" },
	{ "surfactant", "phi_rcp", RB_TYPE_DOUBLE, RB_FIELD( phi_rcp ), 0.0, 1.0, true, NULL, "-",
	  "random close packing fraction in the drag coefficient c(t)" },
	{ "surfactant", "drag_region", RB_TYPE_CHOICE, RB_FIELD( drag_region ), 0, 0, false, "everywhere|front", "-",
	  "where the drag -c(t) (v - u) acts: everywhere, or only inside the front R_s (no drag on the disks ahead)" },
	{ "run", "engine", RB_TYPE_ENGINE, RB_FIELD( engine ), 0, 0, false, NULL, "-",
	  "contact engine: box2d (Box2D v3 solver) or reference (spring-dashpot disks)" },
	{ "run", "dt", RB_TYPE_DOUBLE, RB_FIELD( dt ), 0.0, 1.0, false, NULL, "tau",
	  "largest time step; 0 = engine default (box2d 0.1, reference from stiffness and mass)" },
	{ "run", "front_step", RB_TYPE_DOUBLE, RB_FIELD( front_step ), 0.0, 10.0, false, NULL, "d",
	  "largest advance of the front R_s per step: dt(t) = min(run.dt, front_step / U(t)); 0 = steps of run.dt" },
	{ "run", "substep", RB_TYPE_DOUBLE, RB_FIELD( substep ), 1e-4, 1.0, false, NULL, "tau",
	  "longest Box2D sub-step; a step takes ceil(dt / substep) of them (the reference engine ignores it)" },
	{ "run", "stop_time", RB_TYPE_DOUBLE, RB_FIELD( stop_time ), 0.0, 1.0e9, false, NULL, "tau",
	  "end time of the run; 0 = no time limit" },
	{ "run", "stop_front_fraction", RB_TYPE_DOUBLE, RB_FIELD( stop_front_fraction ), 0.0, 1.0, false, NULL, "-",
	  "end when the front R_s reaches this fraction of R_sys; 0 = off" },
	{ "run", "frames", RB_TYPE_INT, RB_FIELD( frames ), 2, 100000, false, NULL, "-",
	  "number of frames written, the initial and final states included" },
	{ "run", "frame_spacing", RB_TYPE_CHOICE, RB_FIELD( frame_spacing ), 0, 0, false, "log|linear", "-",
	  "frame times equally spaced in log(t) or in t" },
	{ "run", "output", RB_TYPE_PATH, RB_FIELD( output ), 0, 0, false, NULL, "-",
	  "trajectory file (H5MD); relative to the working directory" },
	{ "run", "compress", RB_TYPE_BOOL, RB_FIELD( compress ), 0, 0, false, NULL, "-",
	  "deflate the frames' positions and velocities: about half the file; false writes frames faster" },
	{ "run", "stress", RB_TYPE_BOOL, RB_FIELD( stress ), 0, 0, false, NULL, "-",
	  "write every disk's virial of its contact and attraction forces in every frame (docs/output-format.md#stress)" },
	{ "box2d", "sleep", RB_TYPE_BOOL, RB_FIELD( sleep ), 0, 0, false, NULL, "-",
	  "let resting islands sleep; a sleeper is woken inside the front or next to a moving disk" },
	{ "box2d", "sleep_velocity", RB_TYPE_DOUBLE, RB_FIELD( sleep_velocity ), 0.0, 10.0, false, NULL, "d/tau",
	  "speed below which a body may fall asleep" },
	{ "box2d", "disable_resting", RB_TYPE_BOOL, RB_FIELD( disable_resting ), 0, 0, false, NULL, "-",
	  "take resting clusters the front has not reached out of Box2D (memory; Box2D's sleep off); back in when disturbed" },
	{ "reference", "stiffness", RB_TYPE_DOUBLE, RB_FIELD( stiffness ), 0.0, 1.0e9, true, NULL, "k/d",
	  "normal spring constant of a contact" },
	{ "reference", "damping", RB_TYPE_DOUBLE, RB_FIELD( damping ), 0.0, 1.0e6, false, NULL, "1/tau",
	  "normal damping rate of a contact (force = damping * reduced mass * normal speed)" },
	{ "eos", "wall_speed", RB_TYPE_DOUBLE, RB_FIELD( wall_speed ), 0.0, 10.0, false, NULL, "d/tau",
	  "0 = the surfactant run; > 0: the equation-of-state run, the wall moving inward at this speed, no surfactant "
	  "(docs/mechanics.md#the-equation-of-state-run)" },
	{ "eos", "drag", RB_TYPE_DOUBLE, RB_FIELD( eos_drag ), 0.0, 1.0e6, true, NULL, "k tau/d",
	  "the equation-of-state run: drag coefficient on every disk, the fluid at rest (the damping)" },
	{ "eos", "phi_end", RB_TYPE_DOUBLE, RB_FIELD( phi_end ), 0.0, 0.95, true, NULL, "-",
	  "the equation-of-state run ends when the disks' area is this fraction of the wall's disk" },
	{ "units", "d", RB_TYPE_DOUBLE, RB_FIELD( unit_d ), 0.0, 1.0, false, NULL, "m",
	  "mean particle diameter; with dgamma, enables SI conversions; 0 = none" },
	{ "units", "dgamma", RB_TYPE_DOUBLE, RB_FIELD( unit_dgamma ), 0.0, 10.0, false, NULL, "N/m",
	  "surface-tension contrast in SI; 0 = none" },
	{ "units", "mu", RB_TYPE_DOUBLE, RB_FIELD( unit_mu ), 0.0, 10.0, true, NULL, "Pa s",
	  "dynamic viscosity of the water" },
	{ "units", "rho", RB_TYPE_DOUBLE, RB_FIELD( unit_rho ), 0.0, 1.0e5, true, NULL, "kg/m^3",
	  "density of the water" },
};

#define RB_PARAM_COUNT ( (int)( sizeof( rb_param_table ) / sizeof( rb_param_table[0] ) ) )
_Static_assert( RB_PARAM_COUNT <= RB_PARAM_CAPACITY, "rbParams.lines is too short for the key table" );

const rbParamInfo* rb_params_table( int* count )
{
	*count = RB_PARAM_COUNT;
	return rb_param_table;
}

static const rbParamInfo* rb_params_find( const char* section, const char* key )
{
	for ( int i = 0; i < RB_PARAM_COUNT; ++i )
	{
		if ( strcmp( rb_param_table[i].section, section ) == 0 && strcmp( rb_param_table[i].key, key ) == 0 )
		{
			return rb_param_table + i;
		}
	}
	return NULL;
}

static bool rb_section_exists( const char* section )
{
	for ( int i = 0; i < RB_PARAM_COUNT; ++i )
	{
		if ( strcmp( rb_param_table[i].section, section ) == 0 )
		{
			return true;
		}
	}
	return false;
}

static bool rb_choice_allowed( const char* choices, const char* value )
{
	size_t length = strlen( value );
	const char* start = choices;
	while ( *start != '\0' )
	{
		const char* end = strchr( start, '|' );
		size_t item = end != NULL ? (size_t)( end - start ) : strlen( start );
		if ( item == length && strncmp( start, value, length ) == 0 )
		{
			return true;
		}
		if ( end == NULL )
		{
			break;
		}
		start = end + 1;
	}
	return false;
}

// User text quoted in a message: control characters as \xNN (the message stays one line),
// cut with "..." past capacity.
static const char* rb_printable( const char* text, char* buffer, size_t capacity )
{
	size_t used = 0;
	for ( const char* c = text; *c != '\0'; ++c )
	{
		if ( used + 8 >= capacity )
		{
			snprintf( buffer + used, capacity - used, "..." );
			return buffer;
		}
		used += (size_t)snprintf( buffer + used, capacity - used, iscntrl( (unsigned char)*c ) ? "\\x%02x" : "%c",
								  (unsigned char)*c );
	}
	buffer[used] = '\0';
	return buffer;
}

// The longest value "key = value" fits in one of inih's lines, so that the INI raftbox
// records reads back.
static size_t rb_path_max_length( const rbParamInfo* info )
{
	size_t limit = INI_MAX_LINE - 1 - strlen( info->key ) - strlen( " = " );
	return limit < RB_PATH_CAPACITY - 1 ? limit : RB_PATH_CAPACITY - 1;
}

// The resolved INI is recorded in the trajectory and read back by --resume, so a value must
// read back as written: no control characters (a line break would end the line), no
// surrounding spaces (inih strips them) and no " ;" or leading ";" (written after "= ", inih
// would read an inline comment).
static bool rb_path_survives_ini( const char* value )
{
	size_t length = strlen( value );
	if ( isspace( (unsigned char)value[0] ) || isspace( (unsigned char)value[length - 1] ) || value[0] == ';' )
	{
		return false;
	}
	for ( size_t i = 0; i < length; ++i )
	{
		if ( iscntrl( (unsigned char)value[i] ) || ( i > 0 && value[i] == ';' && isspace( (unsigned char)value[i - 1] ) ) )
		{
			return false;
		}
	}
	return true;
}

// Letters, digits, '_' and '-': what an engine is called (engine.c).
static bool rb_is_name( const char* value )
{
	for ( const char* c = value; *c != '\0'; ++c )
	{
		if ( !isalnum( (unsigned char)*c ) && *c != '_' && *c != '-' )
		{
			return false;
		}
	}
	return true;
}

// engine_names ("box2d|reference") comes from the caller: the registry depends on the
// parameters, never the reverse (engine.h); NULL words an engine's range generically.
static void rb_format_range( const rbParamInfo* info, const char* engine_names, char* buffer, int capacity )
{
	switch ( info->type )
	{
		case RB_TYPE_DOUBLE:
			snprintf( buffer, capacity, "a number in %c%g, %g]", info->min_exclusive ? '(' : '[', info->min, info->max );
			break;
		case RB_TYPE_INT:
		case RB_TYPE_SEED:
			snprintf( buffer, capacity, "an integer in [%.0f, %.0f]", info->min, info->max );
			break;
		case RB_TYPE_BOOL:
			snprintf( buffer, capacity, "true or false" );
			break;
		case RB_TYPE_CHOICE:
			snprintf( buffer, capacity, "one of %s", info->choices );
			break;
		case RB_TYPE_ENGINE:
			if ( engine_names != NULL )
			{
				snprintf( buffer, capacity, "one of %s", engine_names );
			}
			else
			{
				snprintf( buffer, capacity, "an engine name (raftbox --help lists them)" );
			}
			break;
		case RB_TYPE_PATH:
			snprintf( buffer, capacity,
					  "a non-empty path of at most %zu characters, without control characters, surrounding "
					  "spaces, a leading \";\" or \" ;\"",
					  rb_path_max_length( info ) );
			break;
	}
}

// Parses value into the field described by info; on failure writes "KEY: WHY (got X, expected Y)".
static rbStatus rb_params_assign( rbParams* params, const rbParamInfo* info, const char* value, rbError* error )
{
	char expected[128];
	rb_format_range( info, NULL, expected, sizeof( expected ) );
	char* field = (char*)params + info->offset;
	const char* bad = "invalid value";

	switch ( info->type )
	{
		case RB_TYPE_DOUBLE:
		{
			char* end = NULL;
			errno = 0;
			double number = strtod( value, &end );
			if ( end == value || *end != '\0' || errno == ERANGE || isfinite( number ) == false )
			{
				bad = "not a number";
				break;
			}
			bool below = info->min_exclusive ? number <= info->min : number < info->min;
			if ( below || number > info->max )
			{
				bad = "out of range";
				break;
			}
			*(double*)field = number;
			return RB_OK;
		}
		case RB_TYPE_INT:
		case RB_TYPE_SEED:
		{
			char* end = NULL;
			errno = 0;
			long long number = strtoll( value, &end, 10 );
			if ( end == value || *end != '\0' || errno == ERANGE )
			{
				bad = "not an integer";
				break;
			}
			if ( (double)number < info->min || (double)number > info->max )
			{
				bad = "out of range";
				break;
			}
			if ( info->type == RB_TYPE_INT )
			{
				*(int*)field = (int)number;
			}
			else
			{
				*(long long*)field = number;
			}
			return RB_OK;
		}
		case RB_TYPE_BOOL:
			if ( strcmp( value, "true" ) == 0 || strcmp( value, "1" ) == 0 || strcmp( value, "yes" ) == 0 )
			{
				*(bool*)field = true;
				return RB_OK;
			}
			if ( strcmp( value, "false" ) == 0 || strcmp( value, "0" ) == 0 || strcmp( value, "no" ) == 0 )
			{
				*(bool*)field = false;
				return RB_OK;
			}
			bad = "not a boolean";
			break;
		case RB_TYPE_CHOICE:
			if ( rb_choice_allowed( info->choices, value ) )
			{
				snprintf( field, RB_NAME_CAPACITY, "%s", value );
				return RB_OK;
			}
			bad = "unknown choice";
			break;
		case RB_TYPE_ENGINE:
			// Whether an engine has this name is for the registry to say (rb_engine_check);
			// here only that it is a name, which the recorded INI reads back unchanged.
			if ( value[0] != '\0' && strlen( value ) < RB_NAME_CAPACITY && rb_is_name( value ) )
			{
				snprintf( field, RB_NAME_CAPACITY, "%s", value );
				return RB_OK;
			}
			bad = "not an engine name";
			break;
		case RB_TYPE_PATH:
			if ( value[0] != '\0' && strlen( value ) <= rb_path_max_length( info ) && rb_path_survives_ini( value ) )
			{
				snprintf( field, RB_PATH_CAPACITY, "%s", value );
				return RB_OK;
			}
			bad = "invalid path";
			break;
	}
	char shown[256];
	return rb_error_set( error, RB_ERR_INPUT, "%s.%s: %s (got \"%s\", expected %s)", info->section, info->key, bad,
						 rb_printable( value, shown, sizeof( shown ) ), expected );
}

typedef struct rbIniContext
{
	rbParams* params;
	rbError* error;
	bool seen[RB_PARAM_COUNT];
	FILE* file;
	int lines_read;	 // inih reads a line, then calls the handler for it
	int error_line;	 // line of the first error the handler found, 0 = none
} rbIniContext;

// Remembers where the first error is and stops accepting values (inih goes on parsing).
static int rb_ini_report( rbIniContext* context )
{
	if ( context->error_line == 0 )
	{
		context->error_line = context->lines_read;
	}
	return 0;
}

// inih reads lines of at most capacity - 1 characters and would take the rest of a longer
// line for a line of its own, which shifts every line number after it: a long line is an error.
// So is a NUL byte, where fgets and inih would end the line and silently drop the rest of it. The
// first error ends the reading, so that an endless stream (/dev/zero) ends too.
static char* rb_ini_reader( char* line, int capacity, void* stream )
{
	rbIniContext* context = stream;
	int c = context->error_line == 0 ? getc( context->file ) : EOF;
	if ( c == EOF )
	{
		return NULL;
	}
	context->lines_read += 1;
	int length = 0;
	while ( true )
	{
		if ( c == '\0' )
		{
			rb_error_set( context->error, RB_ERR_INPUT, "NUL byte in the line (got one at column %d, expected text)",
						  length + 1 );
			rb_ini_report( context );
			return NULL;
		}
		line[length++] = (char)c;
		if ( c == '\n' || length == capacity - 1 || ( c = getc( context->file ) ) == EOF )
		{
			break;
		}
	}
	line[length] = '\0';
	if ( length == capacity - 1 && line[length - 1] != '\n' )
	{
		c = getc( context->file );
		if ( c != '\n' && c != EOF )
		{
			rb_error_set( context->error, RB_ERR_INPUT, "line too long (got more than %d characters, expected at most %d)",
						  capacity - 1, capacity - 1 );
			rb_ini_report( context );
			return NULL;
		}
	}
	return line;
}

static int rb_ini_handler( void* user, const char* section, const char* key, const char* value )
{
	rbIniContext* context = user;
	if ( context->error_line != 0 )
	{
		return 0; // keep the message of the first error
	}
	const rbParamInfo* info = rb_params_find( section, key );
	char section_shown[128], key_shown[128];
	rb_printable( section, section_shown, sizeof( section_shown ) );
	rb_printable( key, key_shown, sizeof( key_shown ) );
	section = section_shown;
	key = key_shown;
	if ( info == NULL )
	{
		if ( rb_section_exists( section ) == false )
		{
			rb_error_set( context->error, RB_ERR_INPUT,
						  "[%s] %s: unknown section (got \"[%s]\", expected one of [system] [forces] [surfactant] "
						  "[run] [box2d] [reference] [units]; see raftbox --print-defaults)",
						  section, key, section );
		}
		else
		{
			rb_error_set( context->error, RB_ERR_INPUT,
						  "%s.%s: unknown key in section [%s] (see raftbox --print-defaults)", section, key, section );
		}
		return rb_ini_report( context );
	}
	int index = (int)( info - rb_param_table );
	if ( context->seen[index] )
	{
		rb_error_set( context->error, RB_ERR_INPUT, "%s.%s: key given twice", section, key );
		return rb_ini_report( context );
	}
	context->seen[index] = true;
	context->params->lines[index] = context->lines_read;
	if ( rb_params_assign( context->params, info, value, context->error ) != RB_OK )
	{
		return rb_ini_report( context );
	}
	return 1;
}

rbStatus rb_params_load( rbParams* params, const char* path, rbError* error )
{
	// O_NONBLOCK: opening a FIFO would wait for a writer; only a regular file is read.
	int descriptor = open( path, O_RDONLY | O_NONBLOCK | O_CLOEXEC );
	struct stat info;
	if ( descriptor < 0 || fstat( descriptor, &info ) != 0 )
	{
		int cause = errno;
		if ( descriptor >= 0 )
		{
			close( descriptor );
		}
		return rb_error_set( error, RB_ERR_INPUT, "%s: error: cannot open the parameter file (%s)", path,
							 strerror( cause ) );
	}
	if ( S_ISREG( info.st_mode ) == false )
	{
		close( descriptor );
		return rb_error_set( error, RB_ERR_INPUT, "%s: error: cannot read the parameter file (%s)", path,
							 S_ISDIR( info.st_mode ) ? strerror( EISDIR )
													 : "not a regular file: a FIFO, socket or device" );
	}
	FILE* file = fdopen( descriptor, "r" );
	if ( file == NULL )
	{
		close( descriptor );
		return rb_error_set( error, RB_ERR_RUNTIME, "raftbox: error: out of memory" );
	}
	rbStatus status = rb_params_load_stream( params, file, path, error );
	fclose( file );
	return status;
}

rbStatus rb_params_load_stream( rbParams* params, FILE* stream, const char* name, rbError* error )
{
	snprintf( params->source, sizeof( params->source ), "%s", name );
	rbIniContext context = { .params = params, .error = error, .file = stream };
	errno = 0;
	int line = ini_parse_stream( rb_ini_reader, &context, rb_ini_handler, &context );
	if ( ferror( stream ) )
	{
		// A read error (EISDIR for a directory stream); inih would take it for the end.
		return rb_error_set( error, RB_ERR_INPUT, "%s: error: cannot read the parameter file (%s)", name,
							 strerror( errno != 0 ? errno : EIO ) );
	}
	if ( line == 0 && context.error_line == 0 )
	{
		return RB_OK;
	}
	char detail[sizeof( error->message )];
	if ( line != 0 && ( context.error_line == 0 || line < context.error_line ) )
	{
		// inih found a syntax error before any value error.
		snprintf( detail, sizeof( detail ), "syntax error (expected \"[section]\" or \"key = value\", lines of at "
											"most %d characters)",
				  INI_MAX_LINE - 1 );
	}
	else
	{
		line = context.error_line;
		snprintf( detail, sizeof( detail ), "%s", error->message );
	}
	return rb_error_set( error, RB_ERR_INPUT, "%s:%d: error: %s", name, line, detail );
}

rbStatus rb_params_set( rbParams* params, const char* assignment, rbError* error )
{
	char shown[256];
	const char* dot = strchr( assignment, '.' );
	const char* equals = strchr( assignment, '=' );
	if ( dot == NULL || equals == NULL || dot > equals )
	{
		return rb_error_set( error, RB_ERR_INPUT,
							 "--set: error: %s: malformed override (expected section.key=value, e.g. system.seed=2)",
							 rb_printable( assignment, shown, sizeof( shown ) ) );
	}
	char section[64], key[64];
	int section_length = (int)( dot - assignment );
	int key_length = (int)( equals - dot - 1 );
	if ( section_length >= (int)sizeof( section ) || key_length >= (int)sizeof( key ) )
	{
		return rb_error_set( error, RB_ERR_INPUT, "--set: error: %s: name too long",
							 rb_printable( assignment, shown, sizeof( shown ) ) );
	}
	snprintf( section, sizeof( section ), "%.*s", section_length, assignment );
	snprintf( key, sizeof( key ), "%.*s", key_length, dot + 1 );
	const rbParamInfo* info = rb_params_find( section, key );
	if ( info == NULL )
	{
		char key_shown[128];
		rb_printable( key, key_shown, sizeof( key_shown ) );
		return rb_error_set( error, RB_ERR_INPUT, "--set: error: %s.%s: unknown key (see raftbox --print-defaults)",
							 rb_printable( section, shown, sizeof( shown ) ), key_shown );
	}
	return rb_params_override( params, info->section, info->key, equals + 1, "--set", error );
}

rbStatus rb_params_override( rbParams* params, const char* section, const char* key, const char* value,
							 const char* option, rbError* error )
{
	const rbParamInfo* info = rb_params_find( section, key );
	assert( info != NULL );
	rbError detail;
	if ( rb_params_assign( params, info, value, &detail ) != RB_OK )
	{
		return rb_error_set( error, RB_ERR_INPUT, "%s: error: %s", option, detail.message );
	}
	params->lines[info - rb_param_table] = -1;
	params->options[info - rb_param_table] = option;
	return RB_OK;
}

void rb_params_where( const rbParams* params, const char* key, char* buffer, int capacity )
{
	const char* dot = strchr( key, '.' );
	int line = 0;
	const char* option = NULL;
	for ( int i = 0; dot != NULL && i < RB_PARAM_COUNT; ++i )
	{
		const rbParamInfo* info = rb_param_table + i;
		if ( strncmp( info->section, key, (size_t)( dot - key ) ) == 0 && info->section[dot - key] == '\0' &&
			 strcmp( info->key, dot + 1 ) == 0 )
		{
			line = params->lines[i];
			option = params->options[i];
		}
	}
	const char* source = params->source[0] != '\0' ? params->source : "parameters";
	if ( line > 0 )
	{
		snprintf( buffer, capacity, "%s:%d", source, line );
	}
	else
	{
		snprintf( buffer, capacity, "%s", line < 0 && option != NULL ? option : source );
	}
}

void rb_params_blame( const rbParams* params, const char* key, rbError* error )
{
	const char* rest = strstr( error->message, ": error: " );
	char where[RB_PATH_CAPACITY + 16];
	rb_params_where( params, key, where, sizeof( where ) );
	char message[sizeof( where ) + sizeof( error->message ) + 16];
	if ( rest != NULL )
	{
		snprintf( message, sizeof( message ), "%s%s", where, rest );
	}
	else
	{
		snprintf( message, sizeof( message ), "%s: error: %s", where, error->message );
	}
	size_t length = strlen( message );
	length = length < sizeof( error->message ) ? length : sizeof( error->message ) - 1;
	memcpy( error->message, message, length );
	error->message[length] = '\0';
}

rbStatus rb_params_validate( const rbParams* p, rbError* error )
{
	char where[RB_PATH_CAPACITY + 16];
	if ( p->stop_time == 0.0 && p->stop_front_fraction == 0.0 )
	{
		rb_params_where( p, "run.stop_front_fraction", where, sizeof( where ) );
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: run.stop_time, run.stop_front_fraction: no stop condition (got both 0, "
							 "expected at least one positive)",
							 where );
	}
	if ( p->phi_init >= p->phi_rcp )
	{
		rb_params_where( p, "system.phi_init", where, sizeof( where ) );
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: system.phi_init: at or above close packing (got %g, expected below "
							 "surfactant.phi_rcp = %g)",
							 where, p->phi_init, p->phi_rcp );
	}
	if ( p->stress && p->disable_resting && strcmp( p->engine, "box2d" ) == 0 )
	{
		rb_params_where( p, "run.stress", where, sizeof( where ) );
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: run.stress: the box2d engine has no contacts for the disks it takes out "
							 "(got box2d.disable_resting = true, expected false with run.stress)",
							 where );
	}
	if ( p->wall_speed > 0.0 && p->phi_end <= p->phi_init )
	{
		rb_params_where( p, "eos.phi_end", where, sizeof( where ) );
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: eos.phi_end: the compression would end before it starts (got %g, expected "
							 "above system.phi_init = %g)",
							 where, p->phi_end, p->phi_init );
	}
	if ( p->wall_speed > 0.0 && strcmp( p->engine, "box2d" ) == 0 && ( p->sleep || p->disable_resting ) )
	{
		const char* key = p->sleep ? "box2d.sleep" : "box2d.disable_resting";
		rb_params_where( p, key, where, sizeof( where ) );
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: %s: the equation-of-state run needs every disk awake in Box2D (the wall "
							 "moves onto resting disks; got true, expected false with eos.wall_speed > 0)",
							 where, key );
	}
	if ( ( p->unit_d > 0.0 ) != ( p->unit_dgamma > 0.0 ) )
	{
		rb_params_where( p, p->unit_d > 0.0 ? "units.d" : "units.dgamma", where, sizeof( where ) );
		return rb_error_set( error, RB_ERR_INPUT,
							 "%s: error: units.d, units.dgamma: physical units need both (got d = %g m, dgamma "
							 "= %g N/m, expected both positive or both 0)",
							 where, p->unit_d, p->unit_dgamma );
	}
	return RB_OK;
}

void rb_params_format_value( const rbParams* params, const rbParamInfo* info, char* buffer, int capacity )
{
	const char* field = (const char*)params + info->offset;
	switch ( info->type )
	{
		case RB_TYPE_DOUBLE:
		{
			// The shortest form that reads back to the same double: 0.3, not 0.29999999999999999.
			double value = *(const double*)field;
			for ( int digits = 15; digits <= 17; ++digits )
			{
				snprintf( buffer, capacity, "%.*g", digits, value );
				if ( strtod( buffer, NULL ) == value )
				{
					break;
				}
			}
			break;
		}
		case RB_TYPE_INT:
			snprintf( buffer, capacity, "%d", *(const int*)field );
			break;
		case RB_TYPE_SEED:
			snprintf( buffer, capacity, "%lld", *(const long long*)field );
			break;
		case RB_TYPE_BOOL:
			snprintf( buffer, capacity, "%s", *(const bool*)field ? "true" : "false" );
			break;
		case RB_TYPE_CHOICE:
		case RB_TYPE_ENGINE:
		case RB_TYPE_PATH:
			snprintf( buffer, capacity, "%s", field );
			break;
	}
}

void rb_params_write_ini( const rbParams* params, FILE* file, const char* engine_names )
{
	bool with_comments = engine_names != NULL;
	const char* section = "";
	if ( with_comments )
	{
		fprintf( file, "; raftbox parameters. Natural units: length d (mean diameter), force k (attraction),\n"
					   "; time tau = (mu rho d^6 / k^2)^(1/3), mass k tau^2 / d. Comments give unit and range.\n" );
	}
	for ( int i = 0; i < RB_PARAM_COUNT; ++i )
	{
		const rbParamInfo* info = rb_param_table + i;
		if ( strcmp( section, info->section ) != 0 )
		{
			section = info->section;
			fprintf( file, "%s[%s]\n", i > 0 ? "\n" : ( with_comments ? "\n" : "" ), section );
		}
		char value[RB_PATH_CAPACITY + 32];
		char range[128];
		rb_params_format_value( params, info, value, sizeof( value ) );
		rb_format_range( info, engine_names, range, sizeof( range ) );
		if ( with_comments )
		{
			fprintf( file, "; %s [%s]; %s\n", info->help, info->unit, range );
		}
		fprintf( file, "%s = %s\n", info->key, value );
	}
}

rbUnits rb_params_units( const rbParams* p )
{
	rbUnits units = { 0 };
	if ( p->unit_d <= 0.0 || p->unit_dgamma <= 0.0 )
	{
		return units;
	}
	// dgamma in natural units is dgamma_SI / (k / d), so k = dgamma_SI d / dgamma.
	units.defined = true;
	units.length_m = p->unit_d;
	units.force_N = p->unit_dgamma * p->unit_d / p->dgamma;
	units.time_s = cbrt( p->unit_mu * p->unit_rho * pow( p->unit_d, 6.0 ) / ( units.force_N * units.force_N ) );
	units.mass_kg = units.force_N * units.time_s * units.time_s / units.length_m;
	units.velocity_m_per_s = units.length_m / units.time_s;
	return units;
}
