// The error message helper shared by every module.
#include "status.h"

#include <stdarg.h>
#include <stdio.h>

rbStatus rb_error_set( rbError* error, rbStatus status, const char* format, ... )
{
	if ( error != NULL )
	{
		va_list args;
		va_start( args, format );
		vsnprintf( error->message, sizeof( error->message ), format, args );
		va_end( args );
	}
	return status;
}
