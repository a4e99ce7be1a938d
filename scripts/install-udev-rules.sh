#!/usr/bin/env bash
# Gives the logged-in user (and group video) access to the capture cameras:
# installs scripts/udev/70-mocap-cameras.rules into /etc/udev/rules.d, reloads
# udev and applies the rules to the cameras already plugged in. Safe to run
# again: an installed file that is already up to date is left as it is.
#
#   sudo bash scripts/install-udev-rules.sh [--blacklist-gspca]
#
# --blacklist-gspca also writes /etc/modprobe.d/mocap-ps3eye.conf, so the
# kernel's gspca_ov534 driver no longer binds PS3 Eyes (see --help).
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
rules_name=70-mocap-cameras.rules
rules_source=$here/udev/$rules_name
rules_dir=/etc/udev/rules.d
modprobe_file=/etc/modprobe.d/mocap-ps3eye.conf

usage() {
  cat <<EOF
usage: sudo bash scripts/install-udev-rules.sh [--blacklist-gspca]

Installs $rules_name into $rules_dir (read/write access to
PS3 Eyes, USB 1415:2000, and to /dev/video* for the user at the local seat and
for group video), reloads udev and applies the rules to the cameras plugged in.

  --blacklist-gspca  also write $modprobe_file, which keeps the
                     kernel's gspca_ov534 driver off PS3 Eyes. mocap drives
                     them over libusb and detaches that driver for each take
                     anyway; without it there is nothing to detach, and no
                     other program (a browser, a video call, PipeWire) can
                     open the camera as /dev/videoN in the middle of a
                     session. The price: PS3 Eyes then have no V4L2 node at
                     all, so no 'v4l2:' id, no v4l2-ctl, no webcam use, for
                     them or any other camera that needs gspca_ov534.
                     Undo: sudo rm $modprobe_file, then re-plug.
  -h, --help         this text
EOF
}

blacklist_gspca=false
for arg in "$@"; do
  case $arg in
    --blacklist-gspca) blacklist_gspca=true ;;
    -h|--help) usage; exit 0 ;;
    *) echo "install-udev-rules.sh: unknown argument '$arg'" >&2; usage >&2; exit 2 ;;
  esac
done

if [ ! -f "$rules_source" ]; then
  echo "install-udev-rules.sh: error: $rules_source is missing (run the script from its place in the project)" >&2
  exit 1
fi

# Containers and chroots usually have no udev: nothing here would take effect.
if ! command -v udevadm >/dev/null 2>&1; then
  echo "install-udev-rules.sh: udevadm not found, so this system does not run udev (a container?)." >&2
  echo "  Nothing was changed. Run this script on the machine the cameras are plugged into;" >&2
  echo "  a container needs the devices passed in from there (e.g. docker --device /dev/bus/usb)." >&2
  exit 1
fi
if [ ! -S /run/udev/control ]; then
  echo "install-udev-rules.sh: udevadm is installed but the udev daemon is not running" >&2
  echo "  (no /run/udev/control; a container?). Nothing was changed. Run this script on the" >&2
  echo "  machine the cameras are plugged into." >&2
  exit 1
fi

if [ "$(id -u)" -ne 0 ]; then
  what=$rules_dir
  if [ "$blacklist_gspca" = true ]; then what="$rules_dir and $modprobe_file"; fi
  echo "install-udev-rules.sh: needs root, to write to $what." >&2
  echo "  Run: sudo bash $0 $*" >&2
  exit 1
fi

# Writes $2 to $1 (mode 0644) unless it already holds exactly that; says which.
install_file() {
  local target=$1 source=$2
  if [ -f "$target" ] && cmp -s "$source" "$target"; then
    echo "$target is already up to date"
  else
    mkdir -p "$(dirname "$target")"
    install -m 0644 "$source" "$target"
    echo "wrote $target"
  fi
}

install_file "$rules_dir/$rules_name" "$rules_source"

if [ "$blacklist_gspca" = true ]; then
  conf=$(mktemp)
  trap 'rm -f "$conf"' EXIT
  cat >"$conf" <<'EOF'
# Written by the mocap project's scripts/install-udev-rules.sh --blacklist-gspca.
# mocap drives PS3 Eyes (USB 1415:2000) over libusb; this keeps the kernel's
# gspca_ov534 driver from binding them on plug-in, so they get no /dev/videoN.
# Remove this file (and re-plug) to have the V4L2 node back.
blacklist gspca_ov534
EOF
  install_file "$modprobe_file" "$conf"
  if [ -d /sys/module/gspca_ov534 ]; then
    # The blacklist stops loading on plug-in, not a module already loaded.
    if modprobe -r gspca_ov534 2>/dev/null; then
      echo "unloaded gspca_ov534"
    else
      echo "note: gspca_ov534 is loaded and could not be unloaded (in use?); it goes at the next" \
           "reboot, or: close what uses the PS3 Eyes, sudo modprobe -r gspca_ov534, re-plug them" \
           "(mocap detaches it for each take meanwhile)"
    fi
  fi
fi

# Reload the rules and re-run them for the cameras already plugged in (only
# the USB and video4linux devices, not the whole system).
udevadm control --reload-rules
udevadm trigger --action=change --subsystem-match=usb --subsystem-match=video4linux
udevadm settle --timeout=10 || echo "note: udev is still busy; the rules apply as it catches up"

echo
echo "Done. Cameras plugged in now have the new permissions; if one still fails with"
echo "LIBUSB_ERROR_ACCESS or 'Permission denied', unplug it and plug it back in (in the"
echo "same port: a PS3 Eye's id is its port)."
user=${SUDO_USER:-}
if [ -n "$user" ] && [ "$user" != root ]; then
  if id -nG "$user" | tr ' ' '\n' | grep -qx video; then
    echo "$user is in group video: access works over SSH too."
  else
    echo "Logged in at this machine's own screen, $user gets access through the uaccess tag."
    echo "To capture over SSH or from a service, add $user to group video and log in again:"
    echo "  sudo usermod -aG video $user"
  fi
fi
