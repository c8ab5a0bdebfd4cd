#!/usr/bin/env bash
# Runs the flight firmware (qz_flight_qemu.elf) on QEMU's emulated Cortex-M4F board with its
# UART0 on a TCP server socket: connect a ground station to 127.0.0.1:PORT (QGroundControl: a TCP
# link; MAVProxy: mavproxy.py --master tcp:127.0.0.1:PORT). Runs until stopped (Ctrl-C, SIGTERM).
#
#   firmware/port/qemu-m4/run-flight.sh [--tcp PORT] [--params FILE] [IMAGE]
#
# PORT defaults to 5760; FILE (the parameter store, kept across runs; created at the first
# PARAM_SET) to qz_flight_params.bin in the current directory; IMAGE to build/arm/qz_flight_qemu.elf.
# Semihosting prints the firmware's boot line on stdout.
set -euo pipefail

me=$(basename "$0")
usage() {
    echo "usage: $me [--tcp PORT] [--params FILE] [IMAGE.elf]" >&2
    exit 2
}

root=$(cd "$(dirname "$0")/../../.." && pwd)
port=5760
params=qz_flight_params.bin
image=$root/build/arm/qz_flight_qemu.elf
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
        -h | --help)
            sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'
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

if ! [[ $port =~ ^[0-9]+$ ]] || ((port < 1 || port > 65535)); then
    echo "$me: --tcp needs a port number in 1..65535, not '$port'" >&2
    exit 2
fi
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
exec qemu-system-arm -M mps2-an386 -nographic -monitor none \
    -serial "tcp:127.0.0.1:$port,server=on,wait=off" \
    -semihosting-config "enable=on,target=native,arg=qz_flight_qemu,arg=$params" \
    -kernel "$image"
