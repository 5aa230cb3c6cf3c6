/* The layouts of the structs the ctypes binding mirrors (ntsmc/native.py checks its own against
 * them when it loads the library): the size of each and the offset and size of each field, by name.
 * Only static const tables; built into the shared library only, not into the FMUs. */
#include <stddef.h>

#include "ntsmc_core.h"
#include "ntsmc_plant_loop.h"
#include "ntsmc_plants.h"

#if defined(NTSMC_SHARED_BUILD) && defined(__GNUC__)
#define NTSMC_EXPORT __attribute__((visibility("default")))
#else
#define NTSMC_EXPORT
#endif

#define FIELD(type, f) {#f, offsetof(type, f), sizeof(((type *)0)->f)},
#define LAW_J(name, inf) FIELD(ntsmc_law_params, name)
#define LAW_D(name, inf) FIELD(ntsmc_law_params, name)
#define LAW_I(name, lo, hi) FIELD(ntsmc_law_params, name)

static const ntsmc_field_layout law_params[] = {
    FIELD(ntsmc_law_params, law) FIELD(ntsmc_law_params, n) NTSMC_LAW_GAINS(LAW_J, LAW_D, LAW_I)};
static const ntsmc_field_layout arm_params[] = {
    FIELD(ntsmc_arm_params, m1) FIELD(ntsmc_arm_params, m2) FIELD(ntsmc_arm_params, l1)
    FIELD(ntsmc_arm_params, l2) FIELD(ntsmc_arm_params, g)};
static const ntsmc_field_layout reference[] = {
    FIELD(ntsmc_reference, n) FIELD(ntsmc_reference, offset) FIELD(ntsmc_reference, amplitude)
    FIELD(ntsmc_reference, omega) FIELD(ntsmc_reference, phase)};
static const ntsmc_field_layout terms49[] = {
    FIELD(ntsmc_terms49, friction) FIELD(ntsmc_terms49, disturbance) FIELD(ntsmc_terms49, friction_scale)
    FIELD(ntsmc_terms49, disturbance_amplitude) FIELD(ntsmc_terms49, disturbance_frequency)};
static const ntsmc_field_layout loop_config[] = {
    FIELD(ntsmc_loop_config, law) FIELD(ntsmc_loop_config, plant) FIELD(ntsmc_loop_config, nominal)
    FIELD(ntsmc_loop_config, terms) FIELD(ntsmc_loop_config, ref) FIELD(ntsmc_loop_config, q0)
    FIELD(ntsmc_loop_config, qdot0) FIELD(ntsmc_loop_config, Ts) FIELD(ntsmc_loop_config, n_sub)};
static const ntsmc_field_layout servo_params[] = {
    FIELD(ntsmc_servo_params, J_m) FIELD(ntsmc_servo_params, N) FIELD(ntsmc_servo_params, J_l)
    FIELD(ntsmc_servo_params, b) FIELD(ntsmc_servo_params, tau_c) FIELD(ntsmc_servo_params, v_s)
    FIELD(ntsmc_servo_params, m_l) FIELD(ntsmc_servo_params, r) FIELD(ntsmc_servo_params, g)};
static const ntsmc_field_layout chain_params[] = {
    FIELD(ntsmc_chain_params, n) FIELD(ntsmc_chain_params, m) FIELD(ntsmc_chain_params, l)
    FIELD(ntsmc_chain_params, b) FIELD(ntsmc_chain_params, g)};
static const ntsmc_field_layout plant_loop_config[] = {
    FIELD(ntsmc_plant_loop_config, kind) FIELD(ntsmc_plant_loop_config, law) FIELD(ntsmc_plant_loop_config, servo)
    FIELD(ntsmc_plant_loop_config, servo_nominal) FIELD(ntsmc_plant_loop_config, chain)
    FIELD(ntsmc_plant_loop_config, chain_nominal) FIELD(ntsmc_plant_loop_config, friction)
    FIELD(ntsmc_plant_loop_config, ref) FIELD(ntsmc_plant_loop_config, q0) FIELD(ntsmc_plant_loop_config, qdot0)
    FIELD(ntsmc_plant_loop_config, Ts) FIELD(ntsmc_plant_loop_config, n_sub)};

#define STRUCT(type, fields) {#type, sizeof(type), sizeof fields / sizeof fields[0], fields},
static const ntsmc_struct_layout layouts[] = {
    STRUCT(ntsmc_law_params, law_params) STRUCT(ntsmc_arm_params, arm_params) STRUCT(ntsmc_reference, reference)
    STRUCT(ntsmc_terms49, terms49) STRUCT(ntsmc_loop_config, loop_config)
    STRUCT(ntsmc_servo_params, servo_params) STRUCT(ntsmc_chain_params, chain_params)
    STRUCT(ntsmc_plant_loop_config, plant_loop_config)};

NTSMC_EXPORT const ntsmc_struct_layout *ntsmc_struct_layouts(size_t *count)
{
    *count = sizeof layouts / sizeof layouts[0];
    return layouts;
}
