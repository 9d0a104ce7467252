/* SPDX-License-Identifier: MIT */
/**
 * @file qimu.h
 * @brief The Arduino library's entry header: `#include <qimu.h>` in a sketch brings in every
 *        public header (qimu/qimu.h, the fixed-point filter and the wire protocol) with C
 *        linkage. The Arduino build tools find a library by
 *        a header at the top of its src/ folder; this is that header.
 */
#ifndef QIMU_ARDUINO_H
#define QIMU_ARDUINO_H

#ifdef __cplusplus
extern "C" {
#endif

#include "qimu/qimu.h"
#include "qimu/cf_q30.h"
#include "qimu/wire.h"

#ifdef __cplusplus
}
#endif

#endif /* QIMU_ARDUINO_H */
