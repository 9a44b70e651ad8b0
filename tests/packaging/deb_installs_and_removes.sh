#!/usr/bin/env bash
# cpack -G DEB, the package inspected with dpkg-deb, then installed and purged in a throwaway
# root: dpkg --root=DIR with an empty, initialised database (this machine's dpkg is untouched).
#   --force-depends: the empty root has none of the Depends (libc6, iproute2, ...) registered.
#   --force-script-chrootless: dpkg would chroot into DIR for the maintainer scripts, which has
#     no /bin/sh; chrootless they run here with DPKG_ROOT=DIR, which our scripts honour (they
#     then touch only DIR and never call systemctl).
source "$(dirname "$0")/common.sh"
(cd "$tmp" && cpack -G DEB --config "$build/CPackConfig.cmake" -B "$tmp/pkg" >"$tmp/cpack.log" 2>&1) || { cat "$tmp/cpack.log"; fail cpack; }
deb=$(ls "$tmp"/pkg/excavator-controller_*_*.deb)
echo "built $(basename "$deb")"

field() { dpkg-deb --field "$deb" "$1"; }
[[ $(field Package) == excavator-controller ]] || fail "Package: $(field Package)"
arch=${EXC_PKG_ARCH:-$(dpkg --print-architecture)}  # the target's (arm64 in the ECU cross build)
[[ $(field Architecture) == "$arch" ]] || fail "Architecture: $(field Architecture), expected $arch"
depends=$(field Depends)
for d in libc6 libstdc++6 iproute2; do grep -q "\b$d\b" <<<"$depends" || fail "Depends lacks $d: $depends"; done
echo "ok Package, Architecture $(field Architecture), Depends: $depends"
conffiles=$(dpkg-deb --info "$deb" conffiles)
[[ $conffiles == $'/etc/excavator/machine.toml\n/etc/excavator/tuning.toml\n/etc/default/excavator-controller' ]] || fail "conffiles: $conffiles"
echo "ok conffiles: $(tr '\n' ' ' <<<"$conffiles")"
contents=$(dpkg-deb --contents "$deb" | awk '{print $6}' | sed 's|^\./||')
for f in "${expected_files[@]}"; do grep -qx "$f" <<<"$contents" || fail "not in the .deb: /$f"; done
echo "ok the .deb holds all ${#expected_files[@]} expected files"
dpkg-deb --ctrl-tarfile "$deb" | tar -x -C "$tmp" ./postinst ./prerm ./postrm
grep -q "systemctl daemon-reload" "$tmp/postinst" || fail "postinst does not reload systemd"
if grep -E -q "systemctl +(start|enable|restart)|deb-systemd-invoke" "$tmp/postinst" "$tmp/prerm" "$tmp/postrm"; then
  fail "a maintainer script starts or enables the service"
fi
echo "ok maintainer scripts: daemon-reload only when systemd runs; nothing starts or enables the unit"

root=$tmp/root
mkdir -p "$root/var/lib/dpkg/info" "$root/var/lib/dpkg/updates" "$root/var/lib/dpkg/triggers"
: >"$root/var/lib/dpkg/status"; : >"$root/var/lib/dpkg/available"
force=(--force-depends --force-script-chrootless)
# A package of another architecture (the ECU's) is staged here only to check it installs and purges.
[[ $arch == "$(dpkg --print-architecture)" ]] || force+=(--force-architecture)
dpkg_r() { dpkg --root="$root" --log="$tmp/dpkg.log" "${force[@]}" "$@"; }
dpkg_r -i "$deb" >"$tmp/dpkg-i.log" 2>&1 || { cat "$tmp/dpkg-i.log"; fail "dpkg -i"; }
[[ $(dpkg-query --root="$root" -W -f='${Status}' excavator-controller) == "install ok installed" ]] || fail "not installed"
for f in "${expected_files[@]}"; do [[ -f $root/$f ]] || fail "dpkg -i did not install /$f"; done
echo "ok dpkg -i into $root: installed, all files there"
# What an operator leaves behind: an edited conffile and an enabled unit; purge removes both.
echo "# edited" >>"$root/etc/default/excavator-controller"
mkdir -p "$root/etc/systemd/system/multi-user.target.wants" "$root/var/log/excavator"
ln -s /lib/systemd/system/excavator-controller.service "$root/etc/systemd/system/multi-user.target.wants/"
echo bb >"$root/var/log/excavator/blackbox.log"
dpkg_r --purge excavator-controller >"$tmp/dpkg-p.log" 2>&1 || { cat "$tmp/dpkg-p.log"; fail "dpkg --purge"; }
dpkg-query --root="$root" -W excavator-controller >/dev/null 2>&1 && fail "still known to dpkg after purge"
left=$(cd "$root" && find . -path ./var/lib/dpkg -prune -o \( -type f -o -type l \) -print)
[[ -z $left ]] || fail "left after purge: $left"
for d in etc/excavator usr/share/excavator usr/share/doc/excavator-controller var/log/excavator; do
  [[ ! -e $root/$d ]] || fail "directory left after purge: /$d"
done
echo "ok dpkg --purge: no file of the package left (conffiles, enable link and black-box dir too)"
echo "PASS"
