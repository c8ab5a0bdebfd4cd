#!/usr/bin/env bash
# Runs the flight firmware (qz_flight_qemu.elf) on QEMU's emulated Cortex-M4F board with its
# UART0 on a TCP server socket: connect a ground station to 127.0.0.1:PORT (QGroundControl: a TCP
# link; MAVProxy: mavproxy.py --master tcp:127.0.0.1:PORT). Runs until stopped (Ctrl-C, SIGTERM).
#
#   firmware/port/qemu-m4/run-flight.sh [--tcp PORT] [--params FILE] [--hil HILPORT] [IMAGE]
#
# PORT defaults to 5760; FILE (the parameter store, kept across runs; created at the first
# PARAM_SET) to qz_flight_params.bin in the current directory; IMAGE to build/arm/qz_flight_qemu.elf.
# --hil: hardware in the loop, UART1 on TCP 127.0.0.1:HILPORT takes the simulator's sensor frames
# (python/quetzal/hil drives both sockets). Semihosting prints the firmware's boot line on stdout.
set -euo pipefail

me=$(basename "$0")
usage() {
    echo "usage: $me [--tcp PORT] [--params FILE] [--hil HILPORT] [IMAGE.elf]" >&2
    exit 2
}

root=$(cd "$(dirname "$0")/../../.." && pwd)
port=5760
params=qz_flight_params.bin
image=$root/build/arm/qz_flight_qemu.elf
hil=
while [[ $# -gt 0 ]]; do
    case $1 in
        --tcp)
            [[ $# -ge 2 ]] || usage
            port=$2
            shift 2
            ;;
        --params)
            [[ $# -ge 2 ]] || usage
            params=$2
            shift 2
            ;;
        --hil)
            [[ $# -ge 2 ]] || usage
            hil=$2
            shift 2
            ;;
        -h | --help)
            sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'
            exit 0
            ;;
        -*)
            usage
            ;;
        *)
            image=$1
            shift
            [[ $# -eq 0 ]] || usage
            ;;
    esac
done

for p in "$port" ${hil:+"$hil"}; do
    if ! [[ $p =~ ^[0-9]+$ ]] || ((p < 1 || p > 65535)); then
        echo "$me: --tcp and --hil need a port number in 1..65535, not '$p'" >&2
        exit 2
    fi
done
# The path reaches the firmware as a semihosting argument: QEMU splits its options at commas,
# and the firmware its command line at spaces.
if [[ -z $params || $params == *[[:space:],]* ]]; then
    echo "$me: --params needs a file name without spaces or commas, not '$params'" >&2
    exit 2
fi
if [[ ! -f $image ]]; then
    echo "$me: no such image: $image (make arm-build builds it)" >&2
    exit 2
fi
command -v qemu-system-arm >/dev/null || {
    echo "$me: qemu-system-arm not found (apt-get install qemu-system-arm)" >&2
    exit 2
}

# exec: a signal to this script stops QEMU itself. wait=off: the firmware boots and flies without
# a ground station connected (its bytes are dropped meanwhile), and one may connect at any time.
# In HIL mode the second -serial (UART1, QEMU mps2.c) carries the lockstep frames; nodelay, as
# each tick waits for the other side's few dozen bytes.
if [[ -n $hil ]]; then
    exec qemu-system-arm -M mps2-an386 -nographic -monitor none \
        -serial "tcp:127.0.0.1:$port,server=on,wait=off,nodelay=on" \
        -serial "tcp:127.0.0.1:$hil,server=on,wait=off,nodelay=on" \
        -semihosting-config "enable=on,target=native,arg=qz_flight_qemu,arg=$params,arg=hil" \
        -kernel "$image"
fi
exec qemu-system-arm -M mps2-an386 -nographic -monitor none \
    -serial "tcp:127.0.0.1:$port,server=on,wait=off" \
    -semihosting-config "enable=on,target=native,arg=qz_flight_qemu,arg=$params" \
    -kernel "$image"
