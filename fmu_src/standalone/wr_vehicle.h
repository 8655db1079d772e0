/*
 * The standalone Vehicle.fmu's parts shared by the vehicle (wr_vehicle.c) and the contact
 * laws with their implicit solves and the small dense solves (wr_contact.c).  C99, libm.
 */
#ifndef WR_VEHICLE_H
#define WR_VEHICLE_H

#include "wr_fmu.h"

enum { PERMANENT, LINEAR, HERTZ };   /* contact choices, in table order (vehicle_model.contact_laws) */

typedef struct {
    int law;
    double C_H, k_c;
} WrContact;

/* P(xi) [N] (Hertz: 0 off the rail). */
double wr_contact_force(const WrContact *c, double xi);
/* xi [m] carrying a static force P >= 0 [N] (0 for permanent contact). */
double wr_static_compression(const WrContact *c, double P);
/* P = law(d - s P): one wheel's force at the end of an implicit step (contact.solve_implicit_contact). */
double wr_implicit_contact(const WrContact *c, double d, double s);
/* The n-wheel implicit solve (contact.ImplicitContacts.solve): P with P_i = law(d_i - (S P)_i),
 * S the n x n step compliance (row-major); scratch holds >= wr_contacts_scratch(n) doubles.
 * 0 if a linear system was singular. */
int wr_implicit_contacts(const WrContact *c, int n, const double *S, const double *d, double *P, double *scratch);
size_t wr_contacts_scratch(int n);
/* X with A X = B (A n x n, B n x m, row-major; both overwritten, X in B), Gaussian
 * elimination with partial pivoting; 0 if A is singular. */
int wr_solve(double *A, double *B, int n, int m);

/* The vehicle's step in parts, for WheelRail.fmu (wr_coupled.c): the start on rails at u0 [m]
 * under G + e_body F0 [N]; the prediction s1 = [x; v; a] without contact forces, F_end [N] on
 * the body at the step end, with the wheels' step compliance *S (nw x nw: x_wheels =
 * x_pred - S P); and its correction by the forces P at the step end, the rails at u_end. */
int wr_vehicle_start(const WrModelArgs *a, const double *u0, double F0, double *s, char *msg);
int wr_vehicle_predict(const WrModelArgs *a, const double *s0, double h, double F_end, double *s1,
                       const double **S, char *msg);
void wr_vehicle_correct(const WrModelArgs *a, double *s1, const double *u_end, const double *P);
WrContact wr_vehicle_contact(const WrModelArgs *a);

#endif /* WR_VEHICLE_H */
