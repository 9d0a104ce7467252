/* SPDX-License-Identifier: MIT */
/**
 * @file magcal.h
 * @brief Magnetometer hard- and soft-iron calibration on the device, float: an ellipsoid fit to
 *        a sphere-coverage-binned set of samples, fed one sample at a time. docs/magcal.md.
 *
 * Model: m_cal = S (m_raw - h), h the hard-iron offset [uT], S the soft-iron matrix (unitless),
 * both in the magnetometer's own axes. The ellipsoid fit gives S symmetric; fed the
 * accelerometer too (qimu_magcal_update_accel_f32()), the calibrator turns it by the rotation
 * the fit cannot see (S = R S_fit), which aligns the calibrated field with the accelerometer. A
 * calibrated field has the same magnitude in every direction: |m_cal| = field_ut.
 *
 * How it works (docs/magcal.md, "The fit"):
 * - Bins: the sphere of directions is cut into QIMU_MAGCAL_BINS equal-area bins (8 bands of
 *   equal height in z, so of equal area by Archimedes' hat-box theorem, times 12 sectors of
 *   30 deg). A sample goes to the bin of its direction from the current centre estimate and
 *   replaces what that bin held: the set stays spread over the sphere whatever the motion, and
 *   dwelling in one pose does not outweigh the rest.
 * - The fit: the linear least-squares ellipsoid x^T A x + 2 b^T x = 1 (9 parameters; the
 *   algebraic fit of Li and Griffiths, "Least squares ellipsoid specific fitting", Proc.
 *   Geometric Modeling and Processing 2004, eq. 1 with the constant fixed, which holds when the
 *   origin is inside the ellipsoid: the data are centred on the current estimate first). Its
 *   normal equations are summed over the bins, one bin per update, so that no update costs more
 *   than one bin plus, once per sweep of the bins, a 9x9 Cholesky solve and a 3x3 Jacobi
 *   eigen-decomposition; S is the symmetric square root of the fitted quadric.
 * - Robustness: a sweep also measures each bin's residual under the previous fit; bins beyond
 *   4 times the median residual (at least outlier_min) are left out of the next fit, and once a
 *   fit covers min_coverage of the sphere, new samples whose magnitude departs from it by more
 *   than gate are not stored at all (a magnet passing).
 * - Publishing: a fit is published (qimu_magcal_apply_f32() uses it) only when its bins cover
 *   at least min_coverage of the sphere, its residual RMS is within max_residual, its
 *   axis ratio within max_axis_ratio, and its offset agrees with the previous sweep's within
 *   agree of the field. Until then, and while a later fit fails these, the last published fit
 *   (or none) stays.
 *
 * Usage: qimu_magcal_config_default_f32(), change what you need, qimu_magcal_init_f32() (or
 * qimu_magcal_restore_f32() with a saved state), then per magnetometer sample
 * qimu_magcal_update_f32() and qimu_magcal_apply_f32() to hand the calibrated sample to the
 * filter. qimu_magcal_save_f32() gives a blob to keep in flash.
 *
 * The object is caller-owned (sizeof(qimu_magcal_f32): 1160 bytes); members are
 * private. No heap, no globals: reentrant. update never fails: a NaN, Inf or out-of-range
 * sample is counted and skipped.
 */
#ifndef QIMU_MAGCAL_H
#define QIMU_MAGCAL_H

#include <stdint.h>

#include "qimu/types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Number of direction bins: 8 bands of equal height in z times 12 sectors of 30 deg. */
#define QIMU_MAGCAL_BANDS   8
#define QIMU_MAGCAL_SECTORS 12
#define QIMU_MAGCAL_BINS    (QIMU_MAGCAL_BANDS * QIMU_MAGCAL_SECTORS)

/** Stored samples are int16 in units of 1/QIMU_MAGCAL_LSB_PER_UT uT: 0.03125 uT, far below any
 *  magnetometer's noise; a sample beyond QIMU_MAGCAL_RANGE_UT on an axis is skipped. */
#define QIMU_MAGCAL_LSB_PER_UT 32.0f
#define QIMU_MAGCAL_RANGE_UT   1000.0f

/** Return values of the config / init / restore calls. */
#define QIMU_MAGCAL_OK         0
#define QIMU_MAGCAL_BAD_CONFIG (-1)
#define QIMU_MAGCAL_BAD_STATE  (-2) /**< restore: wrong version, size or checksum */

/** Version of the saved state (qimu_magcal_saved_f32.version). */
#define QIMU_MAGCAL_SAVED_VERSION 0x4d430001u /* "MC", layout 1 */

/** Tunable parameters; every one has a default (qimu_magcal_config_default_f32()). */
typedef struct {
    /** Fraction of the direction bins a fit must cover to be published, (0, 1].
     *  Default 0.5: a calibration dance covers 0.6 to 0.75 of the bins in the simulated draws,
     *  normal use (turns, tilts up to 15 deg) at most 0.26 (docs/magcal.md, "Figures"). */
    float min_coverage;
    /** Largest residual RMS of a published fit, as a fraction of the field, (0, 1).
     *  Default 0.02. */
    float max_residual;
    /** Largest ratio of the longest to the shortest axis of the fitted ellipsoid, [1, 10].
     *  Default 2 (soft iron of 0.8 to 1.2 per axis gives at most 1.5). */
    float max_axis_ratio;
    /** A published fit's offset must agree with the previous sweep's fit within this fraction
     *  of the field, (0, 1). Default 0.02 (1 uT of a 50 uT field). */
    float agree;
    /** Once a fit covers min_coverage: a sample whose calibrated magnitude departs from the
     *  field by more than this fraction is not stored, (0, 1). Default 0.1. */
    float gate;
    /** Smallest residual beyond which a bin is left out of the next fit, as a fraction of the
     *  field (the bound is 4 median residuals when larger), (0, 1). Default 0.03. */
    float outlier_min;
    /** Field magnitude to scale S to [uT]; 0 (default): det S = 1, so |m_cal| is the geometric
     *  mean of the ellipsoid's semi-axes (the field as the sensor reads it on average). */
    float field_ut;
} qimu_magcal_config_f32;

/** A calibration: m_cal = soft_iron (m_raw - hard_iron_ut). */
typedef struct {
    float hard_iron_ut[3]; /**< offset h [uT], magnetometer axes */
    float soft_iron[3][3]; /**< S, row-major, unitless (symmetric unless aligned) */
    float field_ut;        /**< |m_cal| of the fitted ellipsoid [uT] */
    float coverage;        /**< fraction of the direction bins its samples covered, [0, 1] */
    float residual;        /**< RMS of |m_cal| / field_ut - 1 over the bins used, [0, inf) */
    float axis_ratio;      /**< longest / shortest semi-axis of the raw ellipsoid, >= 1 */
} qimu_magcal_fit_f32;

/** What the calibrator is doing, for a progress display (qimu_magcal_status_f32()). */
typedef struct {
    /** Fraction of the direction bins holding a sample (seen from the current centre), [0, 1]:
     *  the progress figure of a calibration dance. */
    float coverage;
    /** The latest fit (zero until the first sweep solved one); published or not. */
    qimu_magcal_fit_f32 latest;
    uint32_t samples; /**< samples given to update */
    uint32_t stored;  /**< samples stored in a bin */
    uint32_t gated;   /**< samples not stored: magnitude beyond gate of the latest fit */
    uint32_t invalid; /**< samples skipped: NaN, Inf or beyond QIMU_MAGCAL_RANGE_UT */
    uint16_t fits;    /**< fits solved (saturates) */
    uint16_t refused; /**< fits not published (saturates) */
    /** Fits published (saturates). When it changes, the calibrated samples change: reset the
     *  filter (qimu_cf_reset_f32()) so that it learns its magnetic reference from them again
     *  instead of rejecting them as a disturbance for mag_reject_max_s. */
    uint16_t publications;
    uint8_t published; /**< 1 once a fit is published (qimu_magcal_get_f32() returns it) */
    uint8_t outliers;  /**< bins left out of the latest fit */
} qimu_magcal_status_f32;

/** The calibrator object. Members are private: use the functions below. */
typedef struct {
    qimu_magcal_config_f32 cfg;
    int16_t acc[QIMU_MAGCAL_BINS][3]; /* its accelerometer sample [1/1024 m/s^2]; INT16_MIN: none */
    int16_t bin[QIMU_MAGCAL_BINS][3]; /* one sample per bin [1/32 uT]; INT16_MIN: empty */
    uint8_t seen[(QIMU_MAGCAL_BINS + 7) / 8]; /* sweep: bins the samples cover from the fit */
    float align[3][3];                        /* the alignment R (published S = R S_fit) */
    float align_ata[10], align_atb[4];        /* sweep: its normal equations (packed) */
    uint16_t align_used;                      /* sweep: bins summed into them */
    float ata[45], atb[9];                /* normal equations of the sweep, packed upper triangle */
    float centre_ut[3];                   /* the data of this sweep are centred on it */
    float scale_ut;                       /* ... and divided by it */
    float lo_ut[3], hi_ut[3];             /* per-axis extremes of the stored samples (inliers) */
    float sweep_lo_ut[3], sweep_hi_ut[3]; /* sweep: the same, over the bins visited */
    float res2_sum;        /* sweep: squared residuals of the candidate over its inliers */
    float outlier_bound;   /* sweep: bins with a larger residual are left out */
    uint16_t res_hist[16]; /* sweep: histogram of the bins' residuals under the candidate */
    qimu_magcal_fit_f32 cand, evaluated, published; /* solved, then evaluated a sweep later */
    uint32_t samples, stored, gated, invalid;
    uint16_t fits, refused, publications;
    uint16_t cursor;  /* the bin the sweep visits next; QIMU_MAGCAL_BINS: evaluate and solve */
    uint16_t filled;  /* bins holding a sample */
    uint16_t used;    /* sweep: bins summed into the normal equations */
    uint8_t outliers; /* bins left out of the evaluated fit */
    uint8_t have_cand, have_evaluated, have_published;
} qimu_magcal_f32;

/** A saved calibration: a plain struct of 4-byte fields (no padding), for flash. The checksum
 *  covers every byte before it; restore it on the same architecture (byte order, float). */
typedef struct {
    uint32_t version;        /**< QIMU_MAGCAL_SAVED_VERSION */
    qimu_magcal_fit_f32 fit; /**< the published fit */
    uint32_t crc32;          /**< CRC-32 (IEEE 802.3, reflected, as zlib's crc32) */
} qimu_magcal_saved_f32;

/** @brief The defaults documented in qimu_magcal_config_f32. */
void qimu_magcal_config_default_f32(qimu_magcal_config_f32 *cfg);

/** @brief QIMU_MAGCAL_OK if every field is within its documented range, else
 *         QIMU_MAGCAL_BAD_CONFIG. */
int qimu_magcal_config_check_f32(const qimu_magcal_config_f32 *cfg);

/**
 * @brief Start with no samples and no fit.
 * @return QIMU_MAGCAL_OK, or QIMU_MAGCAL_BAD_CONFIG (mc untouched).
 */
int qimu_magcal_init_f32(qimu_magcal_f32 *mc, const qimu_magcal_config_f32 *cfg);

/**
 * @brief One magnetometer sample: bin it (unless gated or invalid) and do one step of the fit.
 * @param[in] mag_raw_ut uncalibrated field [uT], magnetometer axes
 */
void qimu_magcal_update_f32(qimu_magcal_f32 *mc, const qimu_vec3_f32 *mag_raw_ut);

/**
 * @brief One magnetometer sample with the accelerometer sample of the same instant: as
 *        qimu_magcal_update_f32(), and when the accelerometer reads gravity alone (|a| within
 *        5 % of g) the pair also aligns the fit: the ellipsoid fit gives S up to a rotation
 *        (the rotation part of the iron and the magnetometer's misalignment to the
 *        accelerometer); the angle between gravity and the earth field, the same in every
 *        orientation, fixes it (docs/magcal.md, "Alignment"). Without it the heading errs by
 *        up to that rotation (about 1 to 2 deg for a board's soft iron).
 * @param[in] mag_raw_ut uncalibrated field [uT], magnetometer axes
 * @param[in] accel_m_s2 specific force [m/s^2] in the same axes, or NULL
 */
void qimu_magcal_update_accel_f32(qimu_magcal_f32 *mc, const qimu_vec3_f32 *mag_raw_ut,
                                  const qimu_vec3_f32 *accel_m_s2);

/**
 * @brief Calibrate a sample with the published fit: m_cal = S (m_raw - h).
 * @param[in]  mag_raw_ut uncalibrated field [uT], magnetometer axes
 * @param[out] mag_cal_ut calibrated field [uT]; a copy of mag_raw_ut while no fit is
 *                        published (the filter then sees what it would without a calibrator)
 * @return 1 if the published fit was applied, 0 if the sample was copied.
 */
int qimu_magcal_apply_f32(const qimu_magcal_f32 *mc, const qimu_vec3_f32 *mag_raw_ut,
                          qimu_vec3_f32 *mag_cal_ut);

/** @brief The published fit into out; returns 1, or 0 (out untouched) if none is published. */
int qimu_magcal_get_f32(const qimu_magcal_f32 *mc, qimu_magcal_fit_f32 *out);

/** @brief Progress and fit quality (qimu_magcal_status_f32). */
void qimu_magcal_status_get_f32(const qimu_magcal_f32 *mc, qimu_magcal_status_f32 *out);

/**
 * @brief The published fit as a blob to keep in flash (version and CRC-32 filled in).
 * @return 1, or 0 (out untouched) if no fit is published.
 */
int qimu_magcal_save_f32(const qimu_magcal_f32 *mc, qimu_magcal_saved_f32 *out);

/**
 * @brief Start as qimu_magcal_init_f32() does, with the saved fit published: apply() uses it
 *        at once and new samples are gated against it (it covered min_coverage when saved).
 * @return QIMU_MAGCAL_OK, QIMU_MAGCAL_BAD_CONFIG, or QIMU_MAGCAL_BAD_STATE (wrong version,
 *         checksum, or a fit outside the ranges a fit can have); mc untouched on error.
 */
int qimu_magcal_restore_f32(qimu_magcal_f32 *mc, const qimu_magcal_config_f32 *cfg,
                            const qimu_magcal_saved_f32 *saved);

#ifdef __cplusplus
}
#endif

#endif /* QIMU_MAGCAL_H */
