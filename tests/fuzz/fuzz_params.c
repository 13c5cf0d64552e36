// libFuzzer target for the INI parser and validation. An input is an INI file, optionally
// followed by a NUL byte and --set overrides, one per line; the last NUL is the separator, so
// that the INI may hold NUL bytes too (an error of their own). Beyond "no crash, leak or hang",
// it checks a property: parameters that load and validate, written back as INI (as the
// trajectory records them for --resume), load again to the same values.
#include "params.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void fuzz_check_round_trip( const rbParams* params )
{
	char* text = NULL;
	size_t size = 0;
	FILE* stream = open_memstream( &text, &size );
	if ( stream == NULL )
	{
		return;
	}
	rb_params_write_ini( params, stream, "box2d|reference" );
	fclose( stream );
	stream = fmemopen( text, size, "r" );
	rbParams again = rb_params_default();
	rbError error;
	if ( rb_params_load_stream( &again, stream, "written.ini", &error ) != RB_OK ||
		 rb_params_validate( &again, &error ) != RB_OK )
	{
		fprintf( stderr, "written INI does not load back: %s\n%s", error.message, text );
		abort();
	}
	fclose( stream );
	int count = 0;
	const rbParamInfo* table = rb_params_table( &count );
	for ( int i = 0; i < count; ++i )
	{
		char a[RB_PATH_CAPACITY + 32], b[RB_PATH_CAPACITY + 32];
		rb_params_format_value( params, table + i, a, sizeof( a ) );
		rb_params_format_value( &again, table + i, b, sizeof( b ) );
		if ( strcmp( a, b ) != 0 )
		{
			fprintf( stderr, "%s.%s: \"%s\" reads back as \"%s\"\n", table[i].section, table[i].key, a, b );
			abort();
		}
	}
	free( text );
}

int LLVMFuzzerTestOneInput( const uint8_t* data, size_t size )
{
	const uint8_t* separator = NULL;
	for ( size_t k = size; k > 0 && separator == NULL; --k )
	{
		separator = data[k - 1] == '\0' ? data + k - 1 : NULL;
	}
	size_t ini_size = separator != NULL ? (size_t)( separator - data ) : size;
	rbParams params = rb_params_default();
	rbError error;
	// fmemopen refuses an empty buffer: an empty file is a one-byte newline.
	FILE* stream = ini_size > 0 ? fmemopen( (void*)data, ini_size, "r" ) : fmemopen( "\n", 1, "r" );
	if ( stream == NULL )
	{
		return 0;
	}
	rbStatus status = rb_params_load_stream( &params, stream, "fuzz.ini", &error );
	fclose( stream );
	if ( separator != NULL && status == RB_OK )
	{
		char* overrides = strndup( (const char*)separator + 1, size - ini_size - 1 );
		for ( char *line = overrides, *next = NULL; line != NULL && status == RB_OK; line = next )
		{
			next = strchr( line, '\n' );
			if ( next != NULL )
			{
				*next++ = '\0';
			}
			status = rb_params_set( &params, line, &error );
		}
		free( overrides );
	}
	if ( status == RB_OK )
	{
		status = rb_params_validate( &params, &error );
	}
	if ( status == RB_OK )
	{
		fuzz_check_round_trip( &params );
	}
	else if ( strchr( error.message, '\n' ) != NULL || strstr( error.message, "error: " ) == NULL )
	{
		// Every error is one line "WHERE: error: ...".
		fprintf( stderr, "malformed message: %s\n", error.message );
		abort();
	}
	return 0;
}
