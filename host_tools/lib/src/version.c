/* SPDX-License-Identifier: MIT */
#include "qimu/version.h"

uint32_t qimu_version(void)
{
    return ((uint32_t)QIMU_VERSION_MAJOR << 16) | ((uint32_t)QIMU_VERSION_MINOR << 8) |
           (uint32_t)QIMU_VERSION_PATCH;
}
