/*
 * Compares two CSV files of numbers with the same header (as written by `biped simulate --out`
 * and tests/c/master): every field is read with strtod, which is exact for both the shortest
 * round-trip form and %.17g.
 *
 * Usage: csv_compare A.csv B.csv [TOL]
 * Prints "csv_compare: header same|DIFFERS, rows NA/NB, max |diff| X (row R, column NAME),
 * identical K of N fields" and exits 0 when the headers and the row counts are equal and every
 * |a - b| <= TOL (default 0), 1 otherwise.
 */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char* next_line(FILE* f, char** buf, size_t* cap) {
    ssize_t n = getline(buf, cap, f);
    if (n < 0) return NULL;
    if (n > 0 && (*buf)[n - 1] == '\n') (*buf)[n - 1] = '\0';
    return *buf;
}

int main(int argc, char** argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s A.csv B.csv [TOL]\n", argv[0]);
        return 2;
    }
    double tol = argc > 3 ? strtod(argv[3], NULL) : 0.0;
    FILE* fa = fopen(argv[1], "r");
    FILE* fb = fopen(argv[2], "r");
    if (!fa || !fb) {
        fprintf(stderr, "csv_compare: cannot open %s\n", fa ? argv[2] : argv[1]);
        return 2;
    }
    char *la = NULL, *lb = NULL, *header = NULL;
    size_t ca = 0, cb = 0;
    if (!next_line(fa, &la, &ca) || !next_line(fb, &lb, &cb)) {
        fprintf(stderr, "csv_compare: empty file\n");
        return 2;
    }
    int same_header = strcmp(la, lb) == 0;
    header = strdup(la);
    long rows_a = 0, rows_b = 0, total = 0, identical = 0, worst_row = 0, worst_col = -1, ragged = 0;
    double worst = 0.0;
    for (;;) {
        char* a = next_line(fa, &la, &ca);
        char* b = next_line(fb, &lb, &cb);
        if (a) rows_a++;
        if (b) rows_b++;
        if (!a || !b) {
            while (a && next_line(fa, &la, &ca)) rows_a++;
            while (b && next_line(fb, &lb, &cb)) rows_b++;
            break;
        }
        long col = 0;
        for (;;) {
            char *ea, *eb;
            double x = strtod(a, &ea), y = strtod(b, &eb);
            if (ea == a || eb == b) { ragged++; break; }
            double d = fabs(x - y);
            if (x != x || y != y) d = (x != x && y != y) ? 0.0 : INFINITY;
            total++;
            if (d == 0.0) identical++;
            if (d > worst || (worst_col < 0 && d > 0.0)) { worst = d; worst_row = rows_a; worst_col = col; }
            if ((*ea == ',') != (*eb == ',')) { ragged++; break; }
            if (*ea != ',') break;
            a = ea + 1;
            b = eb + 1;
            col++;
        }
    }
    /* the name of the worst column */
    char name[256] = "-";
    if (worst_col >= 0) {
        char* p = header;
        for (long c = 0; c < worst_col && p; c++) {
            p = strchr(p, ',');
            if (p) p++;
        }
        if (p) {
            size_t l = strcspn(p, ",");
            if (l >= sizeof name) l = sizeof name - 1;
            memcpy(name, p, l);
            name[l] = '\0';
        }
    }
    int pass = same_header && rows_a == rows_b && ragged == 0 && worst <= tol;
    printf("csv_compare: header %s, rows %ld/%ld, max |diff| %.3g (row %ld, column %s), identical %ld of %ld fields%s\n",
           same_header ? "same" : "DIFFERS", rows_a, rows_b, worst, worst_row, name, identical, total, ragged ? ", RAGGED rows" : "");
    free(la);
    free(lb);
    free(header);
    fclose(fa);
    fclose(fb);
    return pass ? 0 : 1;
}
