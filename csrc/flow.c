// The surfactant front (Berg-Troian spreading law) and the effective-viscosity drag of docs/model.md ("Forces").
#include "flow.h"

#include <assert.h>
#include <math.h>
#include <string.h>

#define RB_MU_RHO 1.0 // mu rho in natural units, by the choice of tau

rbFlow rb_flow_make( const rbParams* params )
{
	rbFlow flow;
	flow.front_prefactor = params->K * pow( params->dgamma * params->dgamma / RB_MU_RHO, 0.25 );
	flow.drag_prefactor = sqrt( params->phi_rcp * RB_MU_RHO / params->phi_init );
	flow.drag_in_front = strcmp( params->drag_region, "front" ) == 0;
	flow.wall_speed = params->wall_speed;
	flow.wall_start = params->radius;
	flow.eos_drag = params->eos_drag;
	flow.t_start = 0.0;
	if ( flow.wall_speed > 0.0 )
	{
		flow.t_start = rb_flow_time_at_radius( &flow, 1.0 ); // the clock starts at t_hat as before
	}
	return flow;
}

double rb_flow_front_radius( const rbFlow* flow, double t )
{
	assert( t > 0.0 );
	return flow->front_prefactor * pow( t, 0.75 );
}

double rb_flow_front_speed( const rbFlow* flow, double t )
{
	return 0.75 * rb_flow_front_radius( flow, t ) / t;
}

double rb_flow_time_at_radius( const rbFlow* flow, double radius )
{
	assert( radius > 0.0 );
	return pow( radius / flow->front_prefactor, 4.0 / 3.0 );
}

double rb_flow_drag_coefficient( const rbFlow* flow, double t )
{
	assert( t > 0.0 );
	return flow->drag_prefactor / sqrt( t );
}

rbFlowState rb_flow_state( const rbFlow* flow, double t )
{
	if ( flow->wall_speed > 0.0 )
	{
		rbFlowState squeeze = {
			.front_radius = 0.0,
			.front_speed = 0.0,
			.drag_coefficient = flow->eos_drag,
			.drag_radius = INFINITY,
			.wall_radius = flow->wall_start - flow->wall_speed * ( t - flow->t_start ),
			.wall_speed = flow->wall_speed,
		};
		return squeeze;
	}
	rbFlowState state = {
		.front_radius = rb_flow_front_radius( flow, t ),
		.front_speed = rb_flow_front_speed( flow, t ),
		.drag_coefficient = rb_flow_drag_coefficient( flow, t ),
	};
	state.drag_radius = flow->drag_in_front ? state.front_radius : INFINITY;
	return state;
}

rbFlowState rb_flow_at_rest( const rbFlow* flow, double t )
{
	rbFlowState state = {
		.front_radius = 0.0,
		.front_speed = 0.0,
		.drag_coefficient = flow->wall_speed > 0.0 ? flow->eos_drag : rb_flow_drag_coefficient( flow, t ),
		.drag_radius = INFINITY,
	};
	return state;
}

void rb_flow_velocity( const rbFlowState* state, double x, double y, double* ux, double* uy )
{
	double r2 = x * x + y * y;
	if ( r2 >= state->front_radius * state->front_radius || r2 == 0.0 )
	{
		*ux = 0.0;
		*uy = 0.0;
		return;
	}
	double speed_over_r = state->front_speed / sqrt( r2 );
	*ux = speed_over_r * x;
	*uy = speed_over_r * y;
}
