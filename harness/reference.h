/* reference.h: the hand-written laws of reference.c (double, no checks). */
#ifndef RBSTEER_REFERENCE_H
#define RBSTEER_REFERENCE_H

typedef void (*ref_step_fn)(const double *x, const double *xi, const double *p, double dt, double *tau,
                            double *xi_next);

void ref_rbs_paper_known_step_rk4(const double *x, const double *xi, const double *p, double dt, double *tau,
                                  double *xi_next);
void ref_rbs_paper_known_step_euler(const double *x, const double *xi, const double *p, double dt, double *tau,
                                    double *xi_next);
void ref_rbs_paper_adaptive_step_rk4(const double *x, const double *xi, const double *p, double dt, double *tau,
                                     double *xi_next);
void ref_rbs_paper_adaptive_step_euler(const double *x, const double *xi, const double *p, double dt,
                                       double *tau, double *xi_next);
void ref_rbs_smooth_steering_step_rk4(const double *x, const double *xi, const double *p, double dt,
                                      double *tau, double *xi_next);
void ref_rbs_smooth_steering_step_euler(const double *x, const double *xi, const double *p, double dt,
                                        double *tau, double *xi_next);
void ref_rbs_fast_steering_step_rk4(const double *x, const double *xi, const double *p, double dt,
                                    double *tau, double *xi_next);
void ref_rbs_fast_steering_step_euler(const double *x, const double *xi, const double *p, double dt,
                                      double *tau, double *xi_next);

#endif
