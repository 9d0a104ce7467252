/* SPDX-License-Identifier: MIT */
/** @file qimu.h @brief Umbrella header: everything the library offers.
 *  (qimu/quat_q30_float.h, the float conversion helpers for tests and host tools, is not
 *  included: fixed-point firmware never needs float.) */
#ifndef QIMU_QIMU_H
#define QIMU_QIMU_H

#include "qimu/conventions.h"
#include "qimu/types.h"
#include "qimu/version.h"
#include "qimu/fix.h"
#include "qimu/quat_f32.h"
#include "qimu/quat_q30.h"
#include "qimu/cf_f32.h"
#include "qimu/magcal.h"

#endif /* QIMU_QIMU_H */
