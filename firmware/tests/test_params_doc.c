/* docs/parameters.md against the C table: every row, in order, with the same name, path, unit,
 * type, range and default. A row that differs is printed as it should read. */
#include <stdlib.h>
#include <string.h>

#include "qz_test.h"
#include "quetzal/qz_params.h"

#ifndef QZ_PARAMS_DOC
#error "QZ_PARAMS_DOC must name docs/parameters.md (firmware/CMakeLists.txt sets it)"
#endif

static void expected_row(size_t i, char *out, size_t n)
{
    QzParamInfo p;
    qz_params_info(i, &p);
    snprintf(out, n, "| `%s` | `%s` | %s | %s | %.9g | %.9g | %.9g |", p.name, p.path, p.unit,
             p.type == QZ_PARAM_INT32 ? "int32" : "float", (double)p.min_value, (double)p.max_value,
             (double)p.default_value);
}

static void the_parameter_doc_lists_the_c_table(void)
{
    FILE *f = fopen(QZ_PARAMS_DOC, "r");
    QZ_CHECK(f != NULL);
    if (f == NULL) {
        printf("  cannot open %s\n", QZ_PARAMS_DOC);
        return;
    }
    char line[512], want[512];
    size_t row = 0;
    while (fgets(line, sizeof line, f) != NULL) {
        line[strcspn(line, "\r\n")] = '\0';
        if (strncmp(line, "| `", 3) != 0) {
            continue; /* prose, the header and its rule */
        }
        QZ_CHECK(row < qz_params_count());
        if (row < qz_params_count()) {
            expected_row(row, want, sizeof want);
            if (strcmp(line, want) != 0) {
                printf("  row %u reads\n    %s\n  should read\n    %s\n", (unsigned)row, line, want);
                qz_test_failures++;
            }
        }
        row++;
    }
    fclose(f);
    QZ_CHECK(row == qz_params_count());
}

int main(void)
{
    QZ_RUN(the_parameter_doc_lists_the_c_table);
    QZ_TEST_EXIT();
}
