/* SPDX-License-Identifier: MIT */
/** @file qimu.h @brief Umbrella header: every public header of the library.
 *  (qimu/quat_q30_float.h holds only static inline float conversions for tests and host tools:
 *  included here too, it emits no code unless called, so fixed-point firmware that includes
 *  this header still links no float helper. tests/integration/check_headers.sh fails when a
 *  header of lib/include/qimu/ is missing here or lacks its extern "C" guard.) */
#ifndef QIMU_QIMU_H
#define QIMU_QIMU_H

#include "qimu/conventions.h"
#include "qimu/types.h"
#include "qimu/version.h"
#include "qimu/fix.h"
#include "qimu/quat_f32.h"
#include "qimu/quat_q30.h"
#include "qimu/quat_q30_float.h"
#include "qimu/cf_config.h"
#include "qimu/cf_f32.h"
#include "qimu/cf_q30.h"
#include "qimu/wire.h"

#endif /* QIMU_QIMU_H */
