// The surfactant: front radius R_s(t), fluid velocity and the drag coefficient c(t).
#pragma once

#include "params.h"

#include <stdbool.h>

// In natural units mu rho = 1; the formulas keep it explicit so that the algebra reads as in docs/model.md.
typedef struct rbFlow
{
	double front_prefactor; // K (dgamma^2 / (mu rho))^(1/4) [d / tau^(3/4)]
	double drag_prefactor;	// d^2 sqrt(phi_rcp mu rho / phi_init) [k tau^(1/2) / d]
	bool drag_in_front;		// surfactant.drag_region = front: no drag outside R_s
	// The equation-of-state run (eos.wall_speed > 0): no surfactant, the fluid at rest, the drag
	// eos.drag on every disk, the wall at R_w(t) = R_sys - wall_speed (t - t_start).
	double wall_speed; // [d / tau], 0: the surfactant run
	double wall_start; // R_sys [d]
	double t_start;	   // t_hat, when the wall starts moving [tau]
	double eos_drag;   // [k tau / d]
} rbFlow;

rbFlow rb_flow_make( const rbParams* params );

// R_s(t) = K (dgamma^2 / (mu rho))^(1/4) t^(3/4) [d]
double rb_flow_front_radius( const rbFlow* flow, double t );

// U(t) = dR_s/dt = (3/4) R_s / t [d / tau]
double rb_flow_front_speed( const rbFlow* flow, double t );

// The time at which R_s = radius; t_hat = rb_flow_time_at_radius( flow, 1 ) starts every run [tau]
double rb_flow_time_at_radius( const rbFlow* flow, double radius );

// c(t) = d^2 sqrt(phi_rcp mu rho / (phi_init t)) [k tau / d]
double rb_flow_drag_coefficient( const rbFlow* flow, double t );

// The flow at one instant, evaluated once per step.
typedef struct rbFlowState
{
	double front_radius;	 // R_s [d]
	double front_speed;		 // U [d / tau]
	double drag_coefficient; // c [k tau / d]
	double drag_radius;		 // the drag acts at r < drag_radius: R_s or infinity [d]
	double wall_radius;		 // the equation-of-state run's wall R_w; 0: the wall stays at R_sys [d]
	double wall_speed;		 // and its inward speed [d / tau]
} rbFlowState;

// In the equation-of-state run: the fluid at rest, the drag eos.drag, the wall at R_w(t).
rbFlowState rb_flow_state( const rbFlow* flow, double t );

// The flow of the relaxation before the front starts (system.relax_time): the fluid at rest
// everywhere and the drag c(t) on every disk, whatever surfactant.drag_region says (there is no
// front yet to bound it). In the equation-of-state run the drag is eos.drag and the wall at rest
// at R_sys.
rbFlowState rb_flow_at_rest( const rbFlow* flow, double t );

// The drag coefficient at (x, y): c inside drag_radius, 0 beyond [k tau / d].
static inline double rb_flow_drag_at( const rbFlowState* state, double x, double y )
{
	return x * x + y * y < state->drag_radius * state->drag_radius ? state->drag_coefficient : 0.0;
}

// The fluid velocity at (x, y): radially outward at U(t) inside R_s(t), at rest outside [d / tau]
void rb_flow_velocity( const rbFlowState* state, double x, double y, double* ux, double* uy );
