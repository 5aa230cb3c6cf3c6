/* Prints the layout of one controller FMU's serialized FMU state as JSON: its size, and every field
 * of fmu_src/fmi/cosimulation.c's header and of the model's ModelData table (modelStateFields) with its
 * offset from the start of the state, element size, type, element count, range and when the range
 * applies, all computed by offsetof / sizeof in the FMU's own sources compiled for the layout
 * (tests/tests.cmake builds one per layout). tests/test_fmu_state_adversarial.py checks that the fields
 * and the padding cover every byte once, and patches each of them. */
#include <stdio.h>

#include "model.h"

static const char *const typeNames[] = {"f64", "i32", "u32", "u64", "bool"};
static const char *const rangeNames[] = {"none", "finite", "finite_or_inf", "bool", "int"};
static const char *const checkedNames[] = {"always", "after_init", "outside_configuration"};
static const char *const perNames[] = {"all", "joint", "joint2", "matrix", "state"};

static void printFields(const StateField *fields, size_t n, size_t base, int *first)
{
    size_t i;
    for (i = 0; i < n; i++) {
        const StateField *fd = &fields[i];
        printf("%s\n  {\"name\": \"%s\", \"offset\": %lu, \"size\": %u, \"type\": \"%s\", \"count\": %u, "
               "\"range\": \"%s\", \"checked\": \"%s\", \"per\": \"%s\", \"lo\": %ld, \"hi\": %ld}",
               *first ? "" : ",", fd->name, (unsigned long)(base + fd->offset), (unsigned)fd->size,
               typeNames[fd->type], (unsigned)fd->count, rangeNames[fd->range], checkedNames[fd->checked],
               perNames[fd->per], (long)fd->lo, (long)fd->hi);
        *first = 0;
    }
}

int main(void)
{
    size_t nHeader, nModel;
    const StateField *header = stateHeaderFields(&nHeader);
    const StateField *model = modelStateFields(&nModel);
    int first = 1;
    printf("{\"model\": \"%s\", \"fmi\": %d, \"size\": %lu, \"nmax\": %d, \"fields\": [", MODEL_NAME, FMI_VERSION,
           (unsigned long)serializedFMUStateSize(), NTSMC_NMAX);
    printFields(header, nHeader, 0, &first);
    printFields(model, nModel, stateModelDataOffset(), &first);
    printf("\n]}\n");
    return 0;
}
