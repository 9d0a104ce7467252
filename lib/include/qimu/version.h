/* SPDX-License-Identifier: MIT */
/** @file version.h @brief Library version (semantic versioning). */
#ifndef QIMU_VERSION_H
#define QIMU_VERSION_H

#define QIMU_VERSION_MAJOR  0
#define QIMU_VERSION_MINOR  1
#define QIMU_VERSION_PATCH  0
#define QIMU_VERSION_STRING "0.1.0"

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/**
 * @brief Version of the library linked in (which may differ from the header compiled against).
 * @return (major << 16) | (minor << 8) | patch
 */
uint32_t qimu_version(void);

#ifdef __cplusplus
}
#endif

#endif /* QIMU_VERSION_H */
