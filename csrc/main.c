// raftbox: command line. Parses options, resolves the parameters and runs the simulation.
// Exit codes: 0 success, 1 runtime failure, 2 bad input (nothing run, no file written),
// 128 + N when signal N (SIGINT 130, SIGTERM 143) stopped the run cleanly.
#include "build_id.h"
#include "engine.h"
#include "checkpoint.h"
#include "params.h"
#include "run.h"
#include "signals.h"
#include "tasks.h"

#include <hdf5.h>

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char* rb_usage =
	"Usage: raftbox [options] RUN.ini\n"
	"       raftbox --resume FILE.h5 [--threads N] [--quiet]\n"
	"Simulates the surfactant-driven compaction, jamming and fracture of a particulate raft\n"
	"and writes an H5MD trajectory (natural units: d, k, tau; see docs/model.md).\n"
	"\n"
	"Options:\n"
	"  -o, --output FILE.h5      trajectory file (overrides run.output)\n"
	"      --set SECTION.KEY=VALUE\n"
	"                            override one INI value; repeatable, applied in order\n"
	"      --engine NAME         contact engine (overrides run.engine): %s\n"
	"      --threads N           worker threads (default: all %d cores, at most %d used); results do not\n"
	"                            depend on N\n"
	"      --force               replace the output file if it exists (not one a running raftbox writes)\n"
	"      --resume FILE.h5      continue an interrupted run from its last complete frame\n"
	"      --quiet               no progress or summary on stderr\n"
	"      --print-defaults      print a complete, commented INI with every key, default and unit\n"
	"      --version             print the versions of raftbox and the contact libraries\n"
	"  -h, --help                show this help\n"
	"\n"
	"Exit status: 0 success, 1 runtime failure, 2 bad input, 130 (SIGINT) or 143 (SIGTERM)\n"
	"interrupted: the frames written are kept and --resume continues the run.\n";

enum
{
	RB_OPTION_SET = 256,
	RB_OPTION_ENGINE,
	RB_OPTION_THREADS,
	RB_OPTION_FORCE,
	RB_OPTION_QUIET,
	RB_OPTION_DEFAULTS,
	RB_OPTION_VERSION,
	RB_OPTION_RESUME,
};

// What the command line asks for.
typedef enum rbAction
{
	RB_ACTION_RUN,
	RB_ACTION_DEFAULTS,
	RB_ACTION_VERSION,
	RB_ACTION_HELP,
} rbAction;

typedef struct rbOptions
{
	rbAction action;
	const char* output; // -o
	const char* engine; // --engine
	const char* resume; // --resume
	const char* input;	// RUN.ini
	const char** overrides; // --set values, in order (argc entries)
	int override_count;
	int thread_count;
	bool force;
	bool quiet;
} rbOptions;

static rbStatus rb_bad_usage( rbError* error, const char* format, const char* value )
{
	char message[512];
	snprintf( message, sizeof( message ), format, value );
	return rb_error_set( error, RB_ERR_INPUT, "raftbox: error: %s (see raftbox --help)", message );
}

static rbStatus rb_options_threads( const char* value, rbOptions* options, rbError* error )
{
	char* end = NULL;
	long threads = strtol( value, &end, 10 );
	if ( end == value || *end != '\0' || threads < 1 || threads > 64 )
	{
		return rb_bad_usage( error, "--threads: got \"%.200s\", expected an integer in [1, 64]", value );
	}
	options->thread_count = (int)threads;
	return RB_OK;
}

// One option (getopt_long's value); RB_OK or the usage error.
static rbStatus rb_options_apply( int option, const char* value, const char* flag, rbOptions* options,
								  rbError* error )
{
	switch ( option )
	{
		case 'o':
			options->output = value;
			return RB_OK;
		case RB_OPTION_SET:
			if ( strchr( value, '=' ) == NULL )
			{
				// Else "--set system.radius 40" leaves 40 to be taken for a second RUN.ini.
				return rb_bad_usage( error, "--set: got \"%.200s\", expected --set section.key=value", value );
			}
			options->overrides[options->override_count++] = value;
			return RB_OK;
		case RB_OPTION_ENGINE:
			options->engine = value;
			return RB_OK;
		case RB_OPTION_THREADS:
			return rb_options_threads( value, options, error );
		case RB_OPTION_FORCE:
			options->force = true;
			return RB_OK;
		case RB_OPTION_QUIET:
			options->quiet = true;
			return RB_OK;
		case RB_OPTION_RESUME:
			options->resume = value;
			return RB_OK;
		case RB_OPTION_DEFAULTS:
			options->action = RB_ACTION_DEFAULTS;
			return RB_OK;
		case RB_OPTION_VERSION:
			options->action = RB_ACTION_VERSION;
			return RB_OK;
		case 'h':
			options->action = RB_ACTION_HELP;
			return RB_OK;
		case ':':
			return rb_bad_usage( error, "%.200s needs a value", flag );
		default:
			return rb_bad_usage( error, "unknown option %.200s", flag );
	}
}

// Parses argv into options; an informational option (--help, ...) ends the parsing at once.
static rbStatus rb_options_parse( int argc, char** argv, rbOptions* options, rbError* error )
{
	static const struct option table[] = {
		{ "output", required_argument, NULL, 'o' },
		{ "set", required_argument, NULL, RB_OPTION_SET },
		{ "engine", required_argument, NULL, RB_OPTION_ENGINE },
		{ "threads", required_argument, NULL, RB_OPTION_THREADS },
		{ "force", no_argument, NULL, RB_OPTION_FORCE },
		{ "quiet", no_argument, NULL, RB_OPTION_QUIET },
		{ "print-defaults", no_argument, NULL, RB_OPTION_DEFAULTS },
		{ "version", no_argument, NULL, RB_OPTION_VERSION },
		{ "resume", required_argument, NULL, RB_OPTION_RESUME },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	opterr = 0;
	int option;
	while ( ( option = getopt_long( argc, argv, ":o:h", table, NULL ) ) != -1 )
	{
		rbStatus status = rb_options_apply( option, optarg, argv[optind - 1], options, error );
		if ( status != RB_OK || options->action != RB_ACTION_RUN )
		{
			return status;
		}
	}
	if ( options->resume != NULL )
	{
		// The run goes on exactly as recorded: nothing that would change it is accepted.
		if ( optind != argc || options->override_count > 0 || options->output != NULL || options->engine != NULL ||
			 options->force )
		{
			return rb_bad_usage( error, "%s",
								 "--resume takes no RUN.ini, --set, -o, --engine or --force (the file holds the run)" );
		}
		return RB_OK;
	}
	if ( optind != argc - 1 )
	{
		return rb_bad_usage( error, "%s", optind == argc ? "missing RUN.ini" : "expected exactly one RUN.ini" );
	}
	options->input = argv[optind];
	return RB_OK;
}

// The parameters: the INI (or the recorded config), then --set, --engine and -o, validated.
static rbStatus rb_options_params( const rbOptions* options, rbParams* params, rbError* error )
{
	*params = rb_params_default();
	rbStatus status = options->resume != NULL ? rb_checkpoint_read_params( options->resume, params, error )
											  : rb_params_load( params, options->input, error );
	for ( int k = 0; status == RB_OK && k < options->override_count; ++k )
	{
		status = rb_params_set( params, options->overrides[k], error );
	}
	if ( status == RB_OK && options->engine != NULL )
	{
		status = rb_params_override( params, "run", "engine", options->engine, "--engine", error );
	}
	if ( status == RB_OK )
	{
		char where[RB_PATH_CAPACITY + 16] = "--engine";
		if ( options->engine == NULL )
		{
			rb_params_where( params, "run.engine", where, sizeof( where ) );
		}
		status = rb_engine_check( params->engine, where, error );
	}
	if ( status == RB_OK && options->output != NULL )
	{
		status = rb_params_override( params, "run", "output", options->output, "-o", error );
	}
	return status == RB_OK ? rb_params_validate( params, error ) : status;
}

static void rb_print_version( void )
{
	printf( "raftbox %s (build %s, %s)\n", RB_VERSION, RB_BUILD, RB_BUILD_KIND );
	const char* names = rb_engine_names();
	char name[64];
	for ( const char* start = names; *start != '\0'; )
	{
		size_t length = strcspn( start, "|" );
		snprintf( name, sizeof( name ), "%.*s", (int)length, start );
		char description[64];
		rb_engine_find( name )->describe( description, sizeof( description ) );
		printf( "engine %s: %s\n", name, description );
		start += length + ( start[length] == '|' );
	}
}

// The command line goes into the output so a run can be repeated from the file alone.
static char* rb_command_line( int argc, char** argv )
{
	size_t length = 0;
	for ( int k = 0; k < argc; ++k )
	{
		length += strlen( argv[k] ) + 1;
	}
	char* command_line = calloc( length + 1, 1 );
	for ( int k = 0; command_line != NULL && k < argc; ++k )
	{
		strcat( command_line, argv[k] );
		strcat( command_line, k + 1 < argc ? " " : "" );
	}
	return command_line;
}

static int rb_core_count( void )
{
	long cores = sysconf( _SC_NPROCESSORS_ONLN );
	return cores < 1 ? 1 : cores > 64 ? 64 : (int)cores;
}

static int rb_run( const rbOptions* options, int argc, char** argv )
{
	rbParams params;
	rbError error;
	rbStatus status = rb_options_params( options, &params, &error );
	if ( status != RB_OK )
	{
		fprintf( stderr, "%s\n", error.message );
		return (int)status;
	}
	char* command_line = rb_command_line( argc, argv );
	rbRunDef def = rb_run_default();
	def.params = &params;
	def.thread_count = options->thread_count;
	def.quiet = options->quiet;
	def.overwrite = options->force;
	def.command_line = command_line != NULL ? command_line : "";
	def.resume_path = options->resume;
	def.input_path = options->input;
	status = rb_run_execute( &def, &error );
	free( command_line );
	if ( status != RB_OK )
	{
		fprintf( stderr, "%s\n", error.message );
	}
	return status == RB_INTERRUPTED ? 128 + rb_signals_received() : (int)status;
}

int main( int argc, char** argv )
{
	// HDF5 1.10 frees a file whose H5Fclose failed (a full disk) but keeps its id, and its exit
	// handler then closes that id again and crashes; every file is closed before raftbox exits.
	H5dont_atexit();
	rbOptions options = {
		.action = RB_ACTION_RUN,
		.overrides = calloc( (size_t)argc, sizeof( char* ) ),
		.thread_count = rb_core_count(),
	};
	rbError error;
	rbStatus status = options.overrides != NULL ? rb_options_parse( argc, argv, &options, &error )
												 : rb_error_set( &error, RB_ERR_RUNTIME, "raftbox: error: out of memory" );
	int code = (int)status;
	if ( status != RB_OK )
	{
		fprintf( stderr, "%s\n", error.message );
	}
	else if ( options.action == RB_ACTION_DEFAULTS )
	{
		rbParams defaults = rb_params_default();
		rb_params_write_ini( &defaults, stdout, rb_engine_names() );
	}
	else if ( options.action == RB_ACTION_VERSION )
	{
		rb_print_version();
	}
	else if ( options.action == RB_ACTION_HELP )
	{
		printf( rb_usage, rb_engine_names(), rb_core_count(), RB_TASKS_WORKERS );
	}
	else
	{
		code = rb_run( &options, argc, argv );
	}
	free( options.overrides );
	return code;
}
