// SPDX-License-Identifier: MIT
// Bench cases for VQF and BasicVQF (C++ core fetched at bench time from the vqf sdist), built
// with VQF_SINGLE_PRECISION so that every peer computes in float. The objects are constructed
// in the caller's state buffer (placement new; nothing is allocated).
#include <new>

#include "basicvqf.hpp"
#include "bench.h"
#include "vqf.hpp"

namespace {

template <class Filter> void init(void *st)
{
    new (st) Filter(BENCH_DT_S);
}

template <class Filter> void update6(void *st, const bench_sample *s)
{
    static_cast<Filter *>(st)->update(s->gyro_rad_s, s->accel_m_s2);
}

template <class Filter> void update9(void *st, const bench_sample *s)
{
    if (s->mag_new) {
        static_cast<Filter *>(st)->update(s->gyro_rad_s, s->accel_m_s2, s->mag_ut);
    } else {
        static_cast<Filter *>(st)->update(s->gyro_rad_s, s->accel_m_s2);
    }
}

template <class Filter, bool nine> void quat(const void *st, uint32_t out[4])
{
    vqf_real_t q[4];
    if (nine) {
        static_cast<const Filter *>(st)->getQuat9D(q);
    } else {
        static_cast<const Filter *>(st)->getQuat6D(q);
    }
    for (int i = 0; i < 4; i++) {
        out[i] = bench_f32_bits(q[i]);
    }
}

} // namespace

extern "C" const bench_case bench_cases_vqf[] = {
    {"vqf", "6d", "f32", sizeof(VQF), init<VQF>, update6<VQF>, quat<VQF, false>},
    {"vqf", "9d", "f32", sizeof(VQF), init<VQF>, update9<VQF>, quat<VQF, true>},
    {nullptr, nullptr, nullptr, 0, nullptr, nullptr, nullptr},
};

extern "C" const bench_case bench_cases_basicvqf[] = {
    {"basicvqf", "6d", "f32", sizeof(BasicVQF), init<BasicVQF>, update6<BasicVQF>,
     quat<BasicVQF, false>},
    {"basicvqf", "9d", "f32", sizeof(BasicVQF), init<BasicVQF>, update9<BasicVQF>,
     quat<BasicVQF, true>},
    {nullptr, nullptr, nullptr, 0, nullptr, nullptr, nullptr},
};
