#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# usage: run_i2cemu_tests.sh LIBQIMU_I2CEMU.so I2CEMU_CLIENT
# The i2c-dev emulator through the real open/ioctl/read/write path: the client program drives
# the sensor drivers under LD_PRELOAD, once per scenario (every part, every way of transferring,
# every fault kind, both time models, end of trace, self-test), and checks what it saw against
# the emulator's counters; this script checks that each scenario's fault was really injected.
set -u
so=$(realpath "$1") client=$(realpath "$2")
trace=tests/data/rotations-rests.csv.gz
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
pass=0 fail=0

# scenario NAME "ENV..." "CLIENT ARGS" "COUNTER>=MIN ..." [EXPECTED_EXIT]
scenario() {
    local name=$1 envs=$2 args=$3 checks=$4 want_rc=${5:-0} out rc c key min val tr=${TRACE-$trace}
    out=$work/$name.out
    rm -f "$work/$name.cnt"
    # shellcheck disable=SC2086
    env LD_PRELOAD="$so" QIMU_I2CEMU_TRACE="$tr" QIMU_I2CEMU_COUNTERS="$work/$name.cnt" $envs \
        "$client" ${tr:+--trace "$tr"} --counters "$work/$name.cnt" $args >"$out" 2>&1
    rc=$?
    local ok=1
    [ "$rc" = "$want_rc" ] || { echo "  exit $rc, want $want_rc"; ok=0; }
    for c in $checks; do
        key=${c%%>=*} min=${c#*>=}
        val=$(sed -n "s/^$key=//p" "$work/$name.cnt" 2>/dev/null)
        if [ -z "$val" ] || [ "$val" -lt "$min" ]; then
            echo "  counter $key=${val:-missing}, want >= $min"; ok=0
        fi
    done
    if [ "$ok" = 1 ]; then
        pass=$((pass + 1)); echo "ok   $name: $(grep -h '^client:' "$out" | cut -c9-)"
    else
        fail=$((fail + 1)); echo "FAIL $name"; sed 's/^/  | /' "$out"
    fi
}

L="QIMU_I2CEMU_TIME=lockstep"
ALL="nack@30,eio@40x2,timeout@55,again@62x2,short@70x3,drdy_low@100x20,drdy_high@150x5,vanish@300x25"
# The 9-axis parts take about 40 transfers to configure (their magnetometer too), more after
# each fault in the configuration: the faults of the sample reads come later. (A window of 21
# for 20 status polls: it may open on a data read.)
ALL9="nack@30,eio@40x2,timeout@55,again@62x2,short@120x3,drdy_low@150x21,drdy_high@200x5,vanish@350x25"
for part in mpu6050 mpu6500 icm42688 lsm6dsox mpu9250 icm20948; do
    a="--addr 0x68"; [ $part = lsm6dsox ] && a="--addr 0x6A"
    [ $part = icm20948 ] && a="$a --rate 220" # its rates are 1100 / n Hz
    F=$ALL; case $part in mpu9250 | icm20948) F=$ALL9 ;; esac
    scenario "$part-rdwr" "$L QIMU_I2CEMU_PART=$part" "--lockstep --io rdwr $a --samples 400" \
        "samples_consumed>=400"
    scenario "$part-rdwr-faults" "$L QIMU_I2CEMU_PART=$part QIMU_I2CEMU_FAULTS=$F" \
        "--lockstep --io rdwr $a --samples 400" \
        "injected_nack>=1 injected_eio>=2 injected_timeout>=1 injected_again>=2 injected_short>=1
         injected_drdy_low>=20 injected_drdy_high>=1 injected_vanish>=25 returns>=1"
    scenario "$part-smbus-only" "$L QIMU_I2CEMU_PART=$part QIMU_I2CEMU_FUNCS=smbus QIMU_I2CEMU_FAULTS=$F" \
        "--lockstep --io rdwr $a --samples 400" \
        "ioctl_smbus>=400 eopnotsupp>=1 injected_short>=1 injected_vanish>=25 returns>=1"
    scenario "$part-read-write" "$L QIMU_I2CEMU_PART=$part QIMU_I2CEMU_FAULTS=$F" \
        "--lockstep --io rw $a --samples 400" \
        "reads>=400 writes>=400 injected_short>=1 injected_drdy_low>=10 returns>=1"
done
# The LSM6DSOX with a LIS3MDL at 0x1C: two devices on the bus, magnetometer samples checked.
scenario lsm6dsox+lis3mdl "$L QIMU_I2CEMU_PART=lsm6dsox+lis3mdl QIMU_I2CEMU_FAULTS=$ALL" \
    "--lockstep --io rdwr --addr 0x6A --part lsm6dsox+lis3mdl --samples 400" \
    "injected_short>=1 injected_vanish>=25 returns>=1"
scenario lsm6dsox+lis3mdl-smbus "$L QIMU_I2CEMU_PART=lsm6dsox+lis3mdl QIMU_I2CEMU_FUNCS=smbus" \
    "--lockstep --io smbus --addr 0x6A --part lsm6dsox+lis3mdl --samples 400" "ioctl_smbus>=800"
# The node's error paths, with plain I2C and SMBus only.
scenario edges "$L" "--lockstep --io rdwr --samples 20 --edges" "einval>=5 enotty>=1 eopnotsupp>=1"
scenario edges-smbus "$L QIMU_I2CEMU_FUNCS=smbus" "--lockstep --io smbus --samples 20 --edges" \
    "einval>=4 enotty>=1 eopnotsupp>=5"
# Periodic faults over a longer run, the ICM-42688-P FIFO, a wrong address.
scenario periodic "$L QIMU_I2CEMU_FAULTS=eio@7/50,nack@13/97,short@20x2/61,vanish@500x10/900" \
    "--lockstep --io rdwr --samples 2000" "injected_eio>=40 injected_nack>=20 returns>=2"
for part in mpu6050 mpu6500 icm42688 lsm6dsox mpu9250; do
    a=0x68; [ $part = lsm6dsox ] && a=0x6A
    scenario "$part-fifo" "$L QIMU_I2CEMU_PART=$part QIMU_I2CEMU_FAULTS=eio@40x2,short@70x3,vanish@300x25" \
        "--lockstep --io rdwr --addr $a --fifo --samples 400" "fifo_pushed>=400 injected_short>=1 returns>=1"
done
scenario fifo-realtime "QIMU_I2CEMU_TIME=real QIMU_I2CEMU_PART=icm42688 QIMU_I2CEMU_FUNCS=smbus" \
    "--io smbus --fifo --samples 100" "fifo_pushed>=100"
scenario wrong-addr "$L QIMU_I2CEMU_ADDR=0x69" "--lockstep --io rdwr --addr 0x69 --samples 50" \
    "samples_consumed>=50"
# What was served, written as a trace, is what the client read (to the trace's 6 decimals).
scenario served "$L QIMU_I2CEMU_PART=icm42688 QIMU_I2CEMU_SERVED=$work/served.csv" \
    "--lockstep --io rdwr --samples 2000" "samples_consumed>=2000"
TRACE=$work/served.csv scenario served-check "$L QIMU_I2CEMU_PART=icm42688 QIMU_I2CEMU_TRACE=$trace" \
    "--lockstep --io rdwr --samples 2000 --tol-lsb 0.01" "samples_consumed>=2000"
# Real time: samples at 200 Hz on CLOCK_MONOTONIC; the client polls, rows may be skipped.
scenario realtime "QIMU_I2CEMU_TIME=real QIMU_I2CEMU_PART=mpu6500 QIMU_I2CEMU_FAULTS=eio@20x2" \
    "--io rdwr --samples 60" "samples_produced>=60 injected_eio>=2"
# Data-ready stuck high in real time: the client reads the same sample again.
scenario realtime-drdy-high "QIMU_I2CEMU_TIME=real QIMU_I2CEMU_FAULTS=drdy_high@100x200" \
    "--io rdwr --samples 300 --expect-stale" "injected_drdy_high>=100"
# End of trace: the device stops answering; the client gives up after 20 failed probes.
scenario end-nack "$L QIMU_I2CEMU_END=nack" "--lockstep --io rdwr --samples 100000 --until-gone" \
    "end_nacks>=20 source_ended>=1"
scenario end-loop "$L QIMU_I2CEMU_END=loop" "--lockstep --io smbus --samples 9000" \
    "samples_consumed>=9000"
# The 9-axis parts by name: their magnetometer, set up through pass-through and read by the
# part's I2C master, is checked against the trace rows (with the faults: the set-up repeated
# after the device came back).
for part in mpu9250 icm20948; do
    r=200; [ $part = icm20948 ] && r=220
    scenario "$part-named" "$L QIMU_I2CEMU_PART=$part QIMU_I2CEMU_FAULTS=$ALL9" \
        "--lockstep --io rdwr --part $part --rate $r --samples 400 --expect-mag" \
        "injected_short>=1 injected_vanish>=25 returns>=1"
    scenario "$part-named-smbus" "$L QIMU_I2CEMU_PART=$part QIMU_I2CEMU_FUNCS=smbus" \
        "--lockstep --io smbus --part $part --rate $r --samples 400 --expect-mag" "ioctl_smbus>=400"
done
# Self-test through the preload (the part at rest: no trace): passes with the factory response,
# fails at 0.3 of it.
for part in mpu6050 mpu6500 icm42688 lsm6dsox mpu9250 icm20948; do
    a="--addr 0x68"; [ $part = lsm6dsox ] && a="--addr 0x6A"
    [ $part = icm20948 ] && a="$a --rate 220"
    TRACE= scenario "$part-self-test" "$L QIMU_I2CEMU_PART=$part" "--lockstep --io rdwr $a --self-test --samples 1" \
        "status_reads>=10"
    TRACE= scenario "$part-self-test-fail" "$L QIMU_I2CEMU_PART=$part QIMU_I2CEMU_ST_SCALE=0.3,1" \
        "--lockstep --io rdwr $a --self-test --samples 1" "status_reads>=10" 3
done

TRACE= scenario lsm6dsox+lis3mdl-self-test "$L QIMU_I2CEMU_PART=lsm6dsox+lis3mdl" \
    "--lockstep --io rdwr --addr 0x6A --part lsm6dsox+lis3mdl --self-test --samples 1" \
    "status_reads>=10"

# A bad environment fails the open with a one-line message.
msg=$(env LD_PRELOAD="$so" QIMU_I2CEMU_FAULTS=boom@1 "$client" --samples 1 2>&1)
if grep -q "qimu-i2cemu: QIMU_I2CEMU_FAULTS: fault 'boom@1'" <<<"$msg" &&
   grep -q "Invalid argument" <<<"$msg"; then
    pass=$((pass + 1)); echo "ok   bad-env: $(head -1 <<<"$msg")"
else
    fail=$((fail + 1)); echo "FAIL bad-env: $msg"
fi

echo "i2cemu: $pass passed, $fail failed"
[ "$fail" = 0 ]
