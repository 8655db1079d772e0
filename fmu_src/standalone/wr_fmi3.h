/*
 * The FMI 3.0 layer's view of the variable table (wr_fmi3.c): each FMI 3.0 variable, by value
 * reference, is the independent variable `time`, the structural parameter `n_contacts`, or a
 * run of `count` consecutive rows of wr_vars from `first` (an array of count elements, or one
 * scalar).  Generated per FMU (wr_data.c, by fmu_src/standalone_fmi3.py).
 */
#ifndef WR_FMI3_H
#define WR_FMI3_H

#include "fmi3_types.h"
#include "wr_fmu.h"

enum { WR3_TIME, WR3_N_CONTACTS, WR3_ROWS };
#define WR_UINT64 4 /* the type of n_contacts, beside wr_fmu.h's WR_REAL .. WR_STRING */

typedef struct {
    int kind;  /* WR3_TIME | WR3_N_CONTACTS | WR3_ROWS */
    int type;  /* WR_REAL (Float64) | WR_INTEGER (Int32) | WR_BOOLEAN | WR_STRING | WR_UINT64 */
    int first; /* WR3_ROWS: the first row in wr_vars */
    int count; /* WR3_ROWS: the number of rows (elements) */
} Wr3Var;

extern const Wr3Var wr3_vars[];
extern const int wr3_n_vars;
extern const unsigned long long wr3_n_contacts; /* the build's n_contacts */

/* An fmi3 function these FMUs do not support: logged (why), fmi3Error (wr_fmi3_other.c). */
fmi3Status wr3_unsupported(fmi3Instance c, const char *call, const char *why);

#endif /* WR_FMI3_H */
