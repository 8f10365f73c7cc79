#!/usr/bin/env bash
# The CLI as a user runs it: good runs write their files, bad input gives one line naming the
# file/key and a non-zero exit, and nothing half-written is left behind.
set -u
bin=$(realpath "$1")
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail=0
check() {  # check NAME CONDITION...
  local name=$1; shift
  if "$@"; then echo "ok   $name"; else echo "FAIL $name"; fail=1; fi
}

"$bin" simulate --out "$dir/rec.csv" --truth "$dir/truth.json" > "$dir/sim.out"
check "simulate writes recording and truth" test -s "$dir/rec.csv" -a -s "$dir/truth.json"
check "simulate prints a summary" grep -q "truth j1_S1" "$dir/sim.out"

"$bin" calibrate "$dir/rec.csv" --out "$dir/res.json" --angles "$dir/ang.csv" > "$dir/cal.out"
check "calibrate succeeds" test $? -eq 0
check "result has the documented keys" python3 -c "
import json,sys; r=json.load(open('$dir/res.json'))
keys=['j1','j2','heading','carrying_angle_deg','converged','identifiable','reason','iterations','rms_residual','singular_values','solver','solve_ms']
sys.exit(0 if all(k in r for k in keys) and set(r['heading'])>={'a_rad_per_s','b_rad','t_ref_s'} else 1)"
check "angles header" test "$(head -1 "$dir/ang.csv")" = "t,fe_deg,carrying_deg,ps_deg,delta_deg"
"$bin" compare "$dir/res.json" "$dir/ang.csv" "$dir/truth.json" > "$dir/cmp.out"
check "compare prints axis errors" grep -q "axis errors" "$dir/cmp.out"
"$bin" compare "$dir/res.json" "$dir/ang.csv" "$dir/rec.csv" > "$dir/cmp_ref.out"
check "compare against reference angles prints stdev(beta)" grep -q "stdev(beta)" "$dir/cmp_ref.out"
check "compare against reference angles prints the reference's lag" grep -q "^reference lag" "$dir/cmp_ref.out"
check "calibrate prints the reference's clock" grep -q "^reference     its clock" "$dir/cal.out"
check "result.json has the reference's clock" python3 -c "
import json,sys; r=json.load(open('$dir/res.json'))
sys.exit(0 if abs(r['reference_clock']['lag_s']) < 0.005 else 1)"

# convention mistakes and implausible answers are refused with exit 3 and a reason that names them
cat > "$dir/xyzw.yaml" <<'YAML'
sensors: {orientation: {quat_order: xyzw}}
YAML
"$bin" simulate --scenario "$dir/xyzw.yaml" --out "$dir/xyzw.csv" --truth "$dir/xyzw.json" > /dev/null
"$bin" calibrate "$dir/xyzw.csv" --out "$dir/xyzw_res.json" 2> "$dir/xyzw.err" > /dev/null
check "xyzw quaternions: exit 3" test $? -eq 3
check "xyzw quaternions: the reason names the order" grep -q "stored as x, y, z, w" "$dir/xyzw.err"
check "xyzw quaternions: one line" test "$(wc -l < "$dir/xyzw.err")" -eq 1
check "xyzw quaternions: no result written" test ! -e "$dir/xyzw_res.json"
"$bin" calibrate "$dir/rec.csv" --out "$dir/cr.json" --carrying-range 0,5 2> "$dir/cr.err" > /dev/null
check "carrying angle outside --carrying-range: exit 3" test $? -eq 3
check "carrying angle outside --carrying-range: reason" grep -q "implausible carrying angle" "$dir/cr.err"
"$bin" calibrate "$dir/rec.csv" --out "$dir/cr.json" --carrying-range 5,1 2> "$dir/cr2.err" > /dev/null
check "bad --carrying-range: exit 2" test $? -eq 2
# a loose forearm mount: refused (exit 3, one line naming the option: the axis spread, or the
# implausible carrying angle that the axes fitted jointly with delta(t) come to); the default
# recording states its spread in result.json and on stdout
cat > "$dir/loose.yaml" <<'YAML'
motion: {kind: random, duration_s: 30, rate_hz: 40}
mounting: {s2: {loose_deg: 5, loose_bandwidth_hz: 1}}
YAML
"$bin" simulate --scenario "$dir/loose.yaml" --seed 3 --out "$dir/loose.csv" --truth "$dir/loose.json" > /dev/null
"$bin" calibrate "$dir/loose.csv" --out "$dir/loose_res.json" 2> "$dir/loose.err" > /dev/null
check "loose mount: exit 3" test $? -eq 3
check "loose mount: the reason names the loose sensor" grep -qE "loose (mount|sensor)" "$dir/loose.err"
check "loose mount: and the option" grep -qE "max-axis-spread|carrying-range" "$dir/loose.err"
check "loose mount: one line" test "$(wc -l < "$dir/loose.err")" -eq 1
check "loose mount: no result written" test ! -e "$dir/loose_res.json"
check "the spread is in result.json" python3 -c "
import json,sys; s=json.load(open('$dir/res.json'))['axis_spread_deg']
sys.exit(0 if set(s)=={'time','fe','ps'} and 0<max(s.values())<3 else 1)"
check "the spread is printed" grep -q "^axis spread" "$dir/cal.out"
"$bin" calibrate "$dir/rec.csv" --out "$dir/sp.json" --max-axis-spread 0 2> "$dir/sp.err" > /dev/null
check "bad --max-axis-spread: exit 2" test $? -eq 2
# the zero point at a chosen time: the angles there equal the reference angles
"$bin" calibrate "$dir/rec.csv" --out "$dir/z.json" --angles "$dir/z.csv" --zero-at 6.0 > "$dir/z.out"
check "--zero-at: the zero point is printed" grep -q "zero point    reference angles at t = 6.000 s" "$dir/z.out"
check "--zero-at: FE and PS equal the reference there" python3 -c "
import csv,sys
a=[r for r in csv.DictReader(open('$dir/z.csv')) if abs(float(r['t'])-6.0)<1e-9][0]
g=[r for r in csv.DictReader(l for l in open('$dir/rec.csv') if not l.startswith('#')) if abs(float(r['t'])-6.0)<1e-9][0]
sys.exit(0 if abs(float(a['fe_deg'])-float(g['fe_deg']))<1e-3 and abs(float(a['ps_deg'])-float(g['ps_deg']))<1e-3 else 1)"
"$bin" calibrate "$dir/rec.csv" --out "$dir/z2.json" --zero-at 99 2> "$dir/z2.err" > /dev/null
check "--zero-at outside the recording: exit 2" test $? -eq 2
check "--zero-at outside: one line naming it" test "$(wc -l < "$dir/z2.err")" -eq 1 -a -n "$(grep zero_at "$dir/z2.err")"
check "--zero-at outside: nothing written" test ! -e "$dir/z2.json"
# optical reference angles missing (occluded markers: empty fields) over the first 0.5 s: the
# zero point is the first sample with them, stdout and result.json count the missing ones
python3 -c "
lines=open('$dir/rec.csv').read().split('\\n'); out=[]; n=0
for l in lines:
    f=l.split(',')
    if l and not l.startswith('#') and f[0]!='t' and float(f[0])<0.5:
        f[-3]=f[-2]=f[-1]=''; n+=1
    out.append(','.join(f))
open('$dir/occl.csv','w').write('\\n'.join(out))"
"$bin" calibrate "$dir/occl.csv" --out "$dir/occl.json" --angles "$dir/occl_ang.csv" > "$dir/occl.out" 2> "$dir/occl.err"
check "missing reference angles: calibrate succeeds" test $? -eq 0
check "missing reference angles: counted on stdout" grep -q "with reference angles (50 samples without)" "$dir/occl.out"
check "missing reference angles: the zero point after them" grep -q "zero point    reference angles at t = 0.500 s (sample 50)" "$dir/occl.out"
check "missing reference angles: in result.json" python3 -c "
import json,sys; sys.exit(0 if json.load(open('$dir/occl.json'))['reference_missing']==50 else 1)"

# the seed's Fig. 2 for this trial, as a PNG
"$bin" plot trial --angles "$dir/ang.csv" --truth "$dir/truth.json" --out "$dir/fig2.png" > /dev/null
check "plot trial writes a PNG" test "$(head -c 4 "$dir/fig2.png" | tail -c 3)" = "PNG"
# real data: against a recording's reference angles (here with the occluded ones)
"$bin" plot trial --angles "$dir/occl_ang.csv" --truth "$dir/occl.csv" --out "$dir/fig_ref.png" > /dev/null
check "plot trial against a recording's reference writes a PNG" test "$(head -c 4 "$dir/fig_ref.png" | tail -c 3)" = "PNG"

# a sweep of two trials, its plots, and the same sweep sharded and merged
cat > "$dir/sweep.yaml" <<'YAML'
set: {motion: {kind: random, duration_s: 4}}
vary: {model.carrying_angle_deg: [5, 15]}
YAML
"$bin" sweep "$dir/sweep.yaml" --out "$dir/sw" --quiet > /dev/null
check "sweep writes trials.csv and summaries" test -s "$dir/sw/trials.csv" -a -s "$dir/sw/summary.md" -a -s "$dir/sw/summary.json"
"$bin" plot sweep "$dir/sw" > /dev/null
check "plot sweep writes a PNG per key" test -s "$dir/sw/plots/model.carrying_angle_deg.png"

# a degenerate motion: non-zero exit, one line, no files
cat > "$dir/fe_only.yaml" <<'YAML'
motion: {kind: fe_only}
YAML
"$bin" simulate --scenario "$dir/fe_only.yaml" --out "$dir/fe.csv" --truth "$dir/fe.json" > /dev/null
"$bin" calibrate "$dir/fe.csv" --out "$dir/fe_res.json" --angles "$dir/fe_ang.csv" 2> "$dir/err.txt"
rc=$?
check "unidentifiable exits with status 3" test $rc -eq 3
check "unidentifiable says why in one line" test "$(wc -l < "$dir/err.txt")" -eq 1
check "unidentifiable names the reason" grep -q "cannot calibrate" "$dir/err.txt"
check "unidentifiable writes nothing" test ! -e "$dir/fe_res.json" -a ! -e "$dir/fe_ang.csv"
check "the upper arm still: the hinge says why" grep -q "trade off" "$dir/err.txt"

# flexion alone with the shoulder moving: the elbow model refuses, the hinge model answers
cat > "$dir/fe_shoulder.yaml" <<'YAML'
motion: {kind: fe_shoulder, duration_s: 20}
YAML
"$bin" simulate --scenario "$dir/fe_shoulder.yaml" --out "$dir/fs.csv" --truth "$dir/fs.json" > /dev/null
"$bin" calibrate "$dir/fs.csv" --joint elbow --out "$dir/fs_e.json" 2> "$dir/err.txt"
check "flexion only, --joint elbow: exit 3" test $? -eq 3
check "flexion only, --joint elbow: parallel axes named" grep -q "carrying angle" "$dir/err.txt"
"$bin" calibrate "$dir/fs.csv" --out "$dir/fs_h.json" --angles "$dir/fs_h.csv" > "$dir/fs.out"
check "flexion only: answered by the hinge model" grep -q "joint         hinge" "$dir/fs.out"
check "hinge result: joint_model and the axis in sensor 2" \
  python3 -c "import json,sys; j=json.load(open(sys.argv[1])); assert j['joint_model']=='hinge' and len(j['j1_in_s2'])==3 and 'j2' not in j and 'carrying_angle_deg' not in j" "$dir/fs_h.json"
check "hinge angles: PS and carrying empty" test "$(sed -n 2p "$dir/fs_h.csv" | cut -d, -f3,4)" = ","
"$bin" compare "$dir/fs_h.json" "$dir/fs_h.csv" "$dir/fs.json" > "$dir/cmp.out"
check "compare of a hinge answer" grep -q "hinge error" "$dir/cmp.out"
"$bin" plot trial --angles "$dir/fs_h.csv" --truth "$dir/fs.json" --out "$dir/hinge.png" > /dev/null
check "plot of a hinge answer" test "$(head -c 4 "$dir/hinge.png" | tail -c 3)" = "PNG"
"$bin" plot trial --angles "$dir/fs_h.csv" --truth "$dir/fs.json" --out "$dir/no/such/fig.png" 2> "$dir/err.txt"
check "plot with a bad --out: exit 2, one line" test $? -eq 2 -a "$(wc -l < "$dir/err.txt")" -eq 1
"$bin" calibrate "$dir/fs.csv" --joint hinge --online --out "$dir/fs_o.json" --angles "$dir/fs_o.csv" > "$dir/fs_o.out"
check "--joint hinge --online: answered as a hinge" grep -q "joint         hinge" "$dir/fs_o.out"
check "online hinge result: joint_model and the axis in sensor 2" \
  python3 -c "import json,sys; j=json.load(open(sys.argv[1])); assert j['mode']=='online' and j['joint_model']=='hinge' and len(j['j1_in_s2'])==3 and 'j2' not in j" "$dir/fs_o.json"
"$bin" compare "$dir/fs_o.json" "$dir/fs_o.csv" "$dir/fs.csv" > "$dir/cmp_o.out"
check "compare of an online hinge against the reference" grep -q "^hinge error" "$dir/cmp_o.out"
"$bin" calibrate "$dir/fs.csv" --joint knee --out "$dir/x.json" 2> /dev/null
check "--joint knee: exit 2" test $? -eq 2
"$bin" calibrate "$dir/fs.csv" --sensors a,b --out "$dir/x.json" 2> "$dir/err.txt"
check "--sensors on elbowcal's CSV: exit 2 naming the option" test $? -eq 2
check "--sensors on elbowcal's CSV: the message" grep -q "sensors names" "$dir/err.txt"
"$bin" calibrate "$dir/fs.csv" --time-scale 0.001 --out "$dir/x.json" 2> /dev/null
check "--time-scale on elbowcal's CSV: exit 2" test $? -eq 2

# a RepoIMU pair (two files sharing the time column), with a repeated time stamp
printf 'motion: {kind: random, duration_s: 15}\nsensors: {orientation: {source: fusion6d}}\n' > "$dir/raw.yaml"
"$bin" simulate --scenario "$dir/raw.yaml" --out "$dir/raw.csv" --truth "$dir/raw.json" > /dev/null
python3 - "$dir/raw.csv" "$dir/repo1.csv" "$dir/repo2.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(l for l in open(sys.argv[1]) if not l.startswith("#")))
for n, path in ((1, sys.argv[2]), (2, sys.argv[3])):
    with open(path, "w") as f:
        f.write("Time;Vicon Orientation;;;;IMU Acceleration;;;IMU Gyroscope;;;IMU Magnetometer;;\n")
        f.write("s;W;X;Y;Z;X;Y;Z;X;Y;Z;X;Y;Z\n")
        for k, r in enumerate(rows[:1500]):
            acc = [r[f"acc{n}_{a}"] for a in "xyz"]
            gyr = [r[f"gyr{n}_{a}"] for a in "xyz"]
            line = ";".join([r["t"], "1", "0", "0", "0"] + acc + gyr + ["0.2", "0", "-0.4"])
            f.write(line + "\n")
            if k == 700:
                f.write(line + "\n")  # the logger's repeat
PY
"$bin" calibrate "$dir/repo1.csv" "$dir/repo2.csv" --format repoimu --fusion 6d --out "$dir/x.json" 2> "$dir/err.txt"
check "repoimu: a repeated time stamp refused, naming --drop-glitches" grep -q "drop-glitches" "$dir/err.txt"
"$bin" calibrate "$dir/repo1.csv" "$dir/repo2.csv" --format repoimu --fusion 6d --drop-glitches --out "$dir/repo.json" > "$dir/repo.out" 2>&1
check "repoimu --drop-glitches: read, the row counted" \
  python3 -c "import json,sys; assert json.load(open(sys.argv[1]))['glitch_rows']==1" "$dir/repo.json"
check "repoimu --drop-glitches: said on stdout" grep -q "glitches      1 rows" "$dir/repo.out"

# bad CSV: one line naming file, line and column
sed '5s/^\([^,]*\),[^,]*,/\1,oops,/' "$dir/rec.csv" > "$dir/bad.csv"
"$bin" calibrate "$dir/bad.csv" --out "$dir/bad.json" 2> "$dir/err.txt"
rc=$?
check "bad csv exits with status 2" test $rc -eq 2
check "bad csv names line and column" grep -q "bad.csv:5: column 'gyr1_x'" "$dir/err.txt"
check "bad csv writes nothing" test ! -e "$dir/bad.json"

# bad scenario: names the key
printf 'motion: {kind: random, speeed: 3}\n' > "$dir/bad.yaml"
"$bin" simulate --scenario "$dir/bad.yaml" --out "$dir/x.csv" --truth "$dir/x.json" 2> "$dir/err.txt"
check "bad scenario exits with status 2" test $? -eq 2
check "bad scenario names the key" grep -q "motion.speeed" "$dir/err.txt"
check "bad scenario writes nothing" test ! -e "$dir/x.csv"

# a file that does not exist: status 2, one line
"$bin" calibrate "$dir/nowhere.csv" --out "$dir/n.json" 2> "$dir/err.txt"
check "missing file exits with status 2" test $? -eq 2
check "missing file says so in one line" test "$(wc -l < "$dir/err.txt")" -eq 1

# outputs that would overwrite an input or each other: status 2, one line, every file intact
cp "$dir/rec.csv" "$dir/keep.csv"
"$bin" calibrate "$dir/keep.csv" --out "$dir/keep.csv" 2> "$dir/err.txt" > /dev/null
check "--out equal to the input: status 2" test $? -eq 2
check "--out equal to the input: one line" test "$(wc -l < "$dir/err.txt")" -eq 1
check "--out equal to the input: the input intact" cmp -s "$dir/keep.csv" "$dir/rec.csv"
"$bin" calibrate "$dir/rec.csv" --out "$dir/same.json" --angles "$dir/./same.json" 2> "$dir/err.txt" > /dev/null
check "--out equal to --angles: status 2" test $? -eq 2
check "--out equal to --angles: nothing written" test ! -e "$dir/same.json"
(cd "$dir" && "$bin" calibrate rec.csv --out rel.json --angles ./rel.json 2> /dev/null > /dev/null)
check "--out equal to --angles, relative: status 2" test $? -eq 2
"$bin" simulate --out "$dir/both" --truth "$dir/both" 2> /dev/null > /dev/null
check "simulate --out equal to --truth: status 2" test $? -eq 2
check "simulate --out equal to --truth: nothing written" test ! -e "$dir/both"
# a failed command leaves no part of its output
"$bin" calibrate "$dir/rec.csv" --out "$dir/half.json" --angles "$dir/nodir/a.csv" 2> /dev/null > /dev/null
check "unwritable --angles: status 2" test $? -eq 2
check "unwritable --angles: --out not written either" test ! -e "$dir/half.json"
"$bin" simulate --out "$dir/half.csv" --truth "$dir/nodir/t.json" 2> /dev/null > /dev/null
check "unwritable --truth: status 2" test $? -eq 2
check "unwritable --truth: --out not written either" test ! -e "$dir/half.csv"
check "no temporaries left" test -z "$(ls "$dir" | grep '\.tmp\.')"

# seeds and shards are whole numbers in range, nothing else
"$bin" simulate --seed -5 --out "$dir/s.csv" --truth "$dir/s.json" 2> "$dir/err.txt" > /dev/null
check "negative --seed: status 2" test $? -eq 2
check "negative --seed: names the flag" grep -q -- "--seed" "$dir/err.txt"
"$bin" simulate --seed 18446744073709551616 --out "$dir/s.csv" --truth "$dir/s.json" 2> /dev/null > /dev/null
check "overflowing --seed: status 2" test $? -eq 2
check "bad --seed: nothing written" test ! -e "$dir/s.csv"
"$bin" sweep "$dir/sweep.yaml" --out "$dir/shneg" --shard 1/-3 --quiet 2> "$dir/err.txt" > /dev/null
check "negative --shard: status 2" test $? -eq 2
check "negative --shard: names the flag" grep -q -- "--shard" "$dir/err.txt"

# a model file that is not the arm: status 2, one line naming the file
echo "not xml" > "$dir/notxml.xml"
printf 'model: {file: notxml.xml}\n' > "$dir/notxml.yaml"
"$bin" simulate --scenario "$dir/notxml.yaml" --out "$dir/m.csv" --truth "$dir/m.json" 2> "$dir/err.txt" > /dev/null
check "non-MJCF model: status 2" test $? -eq 2
check "non-MJCF model: one line" test "$(wc -l < "$dir/err.txt")" -eq 1
check "non-MJCF model: names the file" grep -q "notxml.xml" "$dir/err.txt"
printf '<mujoco><worldbody><body name="a"><joint type="hinge"/><geom size="0.1"/></body></worldbody></mujoco>\n' > "$dir/other.xml"
printf 'model: {file: other.xml}\n' > "$dir/other.yaml"
"$bin" simulate --scenario "$dir/other.yaml" --out "$dir/m.csv" --truth "$dir/m.json" 2> "$dir/err.txt" > /dev/null
check "another model: status 2" test $? -eq 2
check "another model: names the file and says so" grep -q "other.xml: not the arm model" "$dir/err.txt"


# raw IMU recordings: fusion in calibrate, and the columns validated like the rest
src=$(dirname "$(realpath "$0")")/..
"$bin" simulate --scenario "$src/scenarios/magnetic_lab.yaml" --out "$dir/lab.csv" --truth "$dir/lab.json" > /dev/null
check "fusion9d recording carries acc and mag columns" grep -q "acc1_x.*mag2_z" "$dir/lab.csv"
check "truth records the orientation source" python3 -c "
import json,sys; t=json.load(open('$dir/lab.json'))
sys.exit(0 if t['orientation_source']=='fusion9d' and len(t['incl1_err_deg'])==len(t['t']) else 1)"
python3 - "$dir/lab.csv" "$dir/raw.csv" <<'PY'
import sys
rows = [l.rstrip('\n').split(',') for l in open(sys.argv[1]) if not l.startswith('#')]
keep = [i for i, n in enumerate(rows[0]) if not n.startswith('quat')]
open(sys.argv[2], 'w').write('\n'.join(','.join(r[i] for i in keep) for r in rows) + '\n')
PY
"$bin" calibrate "$dir/raw.csv" --out "$dir/raw.json" > "$dir/raw.out"
check "raw recording without quaternions calibrates (6d by default)" test $? -eq 0
check "result says which orientations" python3 -c "
import json,sys; sys.exit(0 if json.load(open('$dir/raw.json'))['orientation_source']=='6d' else 1)"
"$bin" calibrate "$dir/raw.csv" --fusion 9d --out "$dir/raw9.json" > /dev/null
check "raw recording with --fusion 9d" python3 -c "
import json,sys; sys.exit(0 if json.load(open('$dir/raw9.json'))['orientation_source']=='9d' else 1)"
"$bin" calibrate "$dir/raw.csv" --fusion file --out "$dir/rawf.json" 2> "$dir/rawf.err" > /dev/null
check "--fusion file without quaternions: exit 2, one line naming the column" test $? -eq 2 -a "$(wc -l < "$dir/rawf.err")" -eq 1
check "--fusion file without quaternions: names quat1_w" grep -q "quat1_w" "$dir/rawf.err"
check "--fusion file: no result written" test ! -e "$dir/rawf.json"
"$bin" calibrate "$dir/rec.csv" --fusion 6d --out "$dir/noacc.json" 2> "$dir/noacc.err" > /dev/null
st=$?
check "--fusion 6d without accelerometers: exit 2" test $st -eq 2
check "--fusion 6d without accelerometers: names acc1_x" grep -q "acc1_x" "$dir/noacc.err"
# a raw recording with 2 s of rows lost in the middle: calibrated, and the gap reported
python3 - "$dir/raw.csv" "$dir/rawgap.csv" <<'PY'
import sys
lines = [l for l in open(sys.argv[1]) if not l.startswith('#')]
n = len(lines) - 1
open(sys.argv[2], 'w').write(''.join(lines[:1 + n // 2] + lines[1 + n // 2 + 200:]))
PY
"$bin" calibrate "$dir/rawgap.csv" --out "$dir/rawgap.json" > "$dir/rawgap.out" 2> "$dir/rawgap.err"
check "raw recording with a 2 s gap calibrates" test $? -eq 0
check "the gap is reported" grep -q "gaps          1 in the time column, about 200 samples missing" "$dir/rawgap.out"
check "the gap is in result.json" python3 -c "
import json,sys; g=json.load(open('$dir/rawgap.json'))['time_gaps']
sys.exit(0 if len(g)==1 and g[0]['missing']==200 and abs(g[0]['duration_s']-2.01)<1e-6 else 1)"
cut -d, -f1-7,11- "$dir/raw.csv" > "$dir/partial.csv"  # drops acc1_x .. acc1_z
"$bin" calibrate "$dir/partial.csv" --out "$dir/partial.json" 2> "$dir/partial.err" > /dev/null
st=$?
check "partial accelerometer columns: exit 2" test $st -eq 2
check "partial accelerometer columns: names the missing one" grep -q "column 'acc1_x'.*set of 6" "$dir/partial.err"
"$bin" calibrate "$dir/raw.csv" --fusion 7d --out "$dir/x.json" 2> /dev/null > /dev/null
check "--fusion 7d: exit 2" test $? -eq 2
# other tools' files: an OpenSense .sto (y up), read by extension; the angles as OpenSim .mot.
# Rates derived from orientations carry the headings' drift: a recording without one
printf 'heading: {preset: ""}\n' > "$dir/nodrift.yaml"
"$bin" simulate --scenario "$dir/nodrift.yaml" --out "$dir/nodrift.csv" --truth "$dir/nodrift.json" > /dev/null
python3 - "$dir/nodrift.csv" "$dir/rec.sto" <<'PY'
import sys, math
rows = [l.rstrip('\n').split(',') for l in open(sys.argv[1]) if not l.startswith('#')]
h = rows[0]; ix = {n: i for i, n in enumerate(h)}
c = math.sqrt(0.5)
def mul(a, b):
    return (a[0]*b[0]-a[1]*b[1]-a[2]*b[2]-a[3]*b[3], a[0]*b[1]+a[1]*b[0]+a[2]*b[3]-a[3]*b[2],
            a[0]*b[2]-a[1]*b[3]+a[2]*b[0]+a[3]*b[1], a[0]*b[3]+a[1]*b[2]-a[2]*b[1]+a[3]*b[0])
with open(sys.argv[2], 'w') as f:
    f.write("DataRate=100.000000\nDataType=Quaternion\nversion=3\nOpenSimVersion=4.4\nendheader\n")
    f.write("time\thumerus_imu\tradius_imu\n")
    for r in rows[1:]:
        cells = [r[ix['t']]]
        for s in '12':
            q = [float(r[ix['quat%s_%s' % (s, k)]]) for k in 'wxyz']
            cells.append(','.join(repr(v) for v in mul((c, -c, 0, 0), q)))
        f.write('\t'.join(cells) + '\n')
PY
"$bin" calibrate "$dir/rec.sto" --out "$dir/sto.json" --mot "$dir/sto.mot" > "$dir/sto.out"
check "a .sto file calibrates (rates from the orientations)" test $? -eq 0
check ".mot written with OpenSim's header" grep -q "^endheader" "$dir/sto.mot"
check ".mot has one row per sample" test "$(( $(wc -l < "$dir/sto.mot") - 7 ))" -eq "$(( $(grep -vc '^#' "$dir/nodrift.csv") - 1 ))"
check "rates from the orientations: no gyro heading to take out" python3 -c "
import json,sys; sys.exit(0 if json.load(open('$dir/sto.json'))['gyro_heading'] is False else 1)"
"$bin" calibrate "$dir/rec.sto" --sensors humerus_imu,ulna_imu --out "$dir/sto2.json" 2> "$dir/sto2.err" > /dev/null
st=$?
check ".sto with an unknown sensor: exit 2" test $st -eq 2
check ".sto with an unknown sensor: names it" grep -q "column 'ulna_imu'" "$dir/sto2.err"
"$bin" calibrate "$dir/rec.csv" --quat-order xyzw --out "$dir/qo.json" 2> "$dir/qo.err" > /dev/null
check "--quat-order on elbowcal's own CSV: exit 2" test $? -eq 2

# a 9D-like wandering heading in the orientations, which the gyros do not see: taken out first
# (stdout and result.json say so), not with --gyro-heading off; a bad value: exit 2
cat > "$dir/wander.yaml" <<'YAML'
motion: {kind: random, duration_s: 30, rate_hz: 40}
heading: {preset: "", s2: {kind: wander, amplitude_deg: 120}}
YAML
"$bin" simulate --scenario "$dir/wander.yaml" --out "$dir/wander.csv" --truth "$dir/wander.json" > /dev/null
"$bin" calibrate "$dir/wander.csv" --out "$dir/gh.json" > "$dir/gh.out"
check "wandering heading: calibrated" test $? -eq 0
check "wandering heading: the gyro heading is printed" grep -q "^gyro heading  .* deg (range)" "$dir/gh.out"
check "wandering heading: and in result.json" python3 -c "
import json,sys; r=json.load(open('$dir/gh.json')); sys.exit(0 if r['gyro_heading'] is True and r['gyro_heading_range_deg']>60 else 1)"
"$bin" calibrate "$dir/wander.csv" --out "$dir/gh0.json" --gyro-heading off > "$dir/gh0.out"
check "--gyro-heading off: not taken out" python3 -c "
import json,sys; sys.exit(0 if json.load(open('$dir/gh0.json'))['gyro_heading'] is False else 1)"
check "--gyro-heading off: not printed" test -z "$(grep '^gyro heading' "$dir/gh0.out")"
"$bin" calibrate "$dir/wander.csv" --out "$dir/gh2.json" --gyro-heading yes 2> "$dir/gh2.err" > /dev/null
check "bad --gyro-heading: exit 2" test $? -eq 2
check "bad --gyro-heading: names it" grep -q -- "--gyro-heading" "$dir/gh2.err"

# configuration files that would exhaust the machine or the parser are refused at once
cat > "$dir/bomb.yaml" <<'YAML'
base: {}
set:
  motion:
    file: &a ["x","x","x","x","x","x","x","x","x"]
    speed: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]
    kind: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]
  mounting: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]
  heading: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]
  model: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]
  sensors: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]
vary: {motion.speed: [slow]}
YAML
timeout 20 "$bin" sweep "$dir/bomb.yaml" --out "$dir/bomb" 2> "$dir/bomb.err" > /dev/null
st=$?
check "YAML alias bomb: exit 2 (not a timeout)" test $st -eq 2
check "YAML alias bomb: says so" grep -q "expands to more than" "$dir/bomb.err"
python3 -c "print('motion: ' + '['*3000 + ']'*3000)" > "$dir/deep.yaml"
"$bin" simulate --scenario "$dir/deep.yaml" --out "$dir/deep.csv" --truth "$dir/deep.json" 2> "$dir/deep.err" > /dev/null
st=$?
check "deeply nested YAML: exit 2" test $st -eq 2
check "deeply nested YAML: says so" grep -q "nested too deeply" "$dir/deep.err"

# two sweeps into one directory: the second is refused while the first holds the lock
mkdir -p "$dir/locked"
exec 9> "$dir/locked/.lock"
flock -n 9
"$bin" sweep "$src/scenarios/paper.yaml" --out "$dir/locked" --quiet 2> "$dir/lock.err" > /dev/null
st=$?
exec 9>&-
check "a second sweep into a locked directory: exit 2" test $st -eq 2
check "a second sweep into a locked directory: says why" grep -q "another elbowcal sweep" "$dir/lock.err"
check "a second sweep into a locked directory: wrote no trials" test ! -e "$dir/locked/trials.csv"

# a plot title with quotes and spaces reaches the script as it is (no shell)
"$bin" calibrate "$dir/rec.csv" --out "$dir/pt.json" --angles "$dir/pt.csv" > /dev/null
"$bin" plot trial --angles "$dir/pt.csv" --truth "$dir/truth.json" --out "$dir/it's.png" --title "it's \"quoted\"" > /dev/null 2>&1
check "plot title and path with quotes" test -s "$dir/it's.png"

# online: the result JSON (by nlohmann-json) and the per-sample CSV
"$bin" calibrate "$dir/rec.csv" --online --out "$dir/online.json" --angles "$dir/online.csv" > /dev/null
check "--online: exit 0" test $? -eq 0
check "--online: valid JSON with the axes and the source" python3 -c "
import json,sys; j=json.load(open('$dir/online.json'))
sys.exit(0 if j['mode']=='online' and len(j['j1'])==3 and j['orientation_source']=='file' else 1)"
check "--online: a CSV row per sample" test "$(( $(wc -l < "$dir/online.csv") - 1 ))" -eq "$(( $(grep -vc '^#' "$dir/rec.csv") - 1 ))"

# the two sensors exchanged (the forearm's columns as sensor 1's): the reference angles tell,
# offline and online
python3 - "$dir/rec.csv" "$dir/swap.csv" <<'PY'
import sys
lines = open(sys.argv[1]).read().splitlines()
comments = [l for l in lines if l.startswith('#')]
rows = [l.split(',') for l in lines if not l.startswith('#')]
names = rows[0]
col = {n: i for i, n in enumerate(names)}
order = [col.get(n.replace('1', '2') if n.startswith(('gyr1', 'quat1')) else
                 n.replace('2', '1') if n.startswith(('gyr2', 'quat2')) else n) for n in names]
rows = [rows[0]] + [[r[i] for i in order] for r in rows[1:]]
open(sys.argv[2], 'w').write('\n'.join(comments + [','.join(r) for r in rows]) + '\n')
PY
"$bin" calibrate "$dir/swap.csv" --out "$dir/swap.json" 2> "$dir/swap.err" > /dev/null
check "exchanged sensors: exit 3" test $? -eq 3
check "exchanged sensors: the reason names them" grep -q "two sensors exchanged" "$dir/swap.err"
check "exchanged sensors: no result written" test ! -e "$dir/swap.json"
"$bin" calibrate "$dir/swap.csv" --online --out "$dir/swap_on.json" 2> "$dir/swap_on.err" > /dev/null
check "exchanged sensors online: exit 3" test $? -eq 3
check "exchanged sensors online: the reason names them" grep -q "two sensors exchanged" "$dir/swap_on.err"
check "exchanged sensors online: one line" test "$(wc -l < "$dir/swap_on.err")" -eq 1
check "exchanged sensors online: no result written" test ! -e "$dir/swap_on.json"

# sensor 2's quaternions 5 rows (50 ms at 100 Hz) behind its gyro: found and aligned
python3 - "$dir/rec.csv" "$dir/qlag.csv" <<'PY'
import sys
lines = open(sys.argv[1]).read().splitlines()
head = [l for l in lines if l.startswith('#') or l.startswith('t,')]
rows = [l.split(',') for l in lines if not (l.startswith('#') or l.startswith('t,'))]
names = head[-1].split(',')
quat2 = [i for i, n in enumerate(names) if n.startswith('quat2_')]
out = []
for k, p in enumerate(rows):
    q = rows[max(0, k - 5)]
    out.append(','.join(q[i] if i in quat2 else v for i, v in enumerate(p)))
open(sys.argv[2], 'w').write('\n'.join(head + out) + '\n')
PY
"$bin" calibrate "$dir/qlag.csv" --out "$dir/qlag.json" > "$dir/qlag.out" 2>&1
check "quaternions behind their gyro: exit 0" test $? -eq 0
check "quaternions behind their gyro: the lag is named" grep -q "sensor 2's quaternions were 50 ms (5 samples) behind its gyro" "$dir/qlag.out"
check "quaternions behind their gyro: quat_lag_s in the JSON" python3 -c "
import json,sys; j=json.load(open('$dir/qlag.json')); sys.exit(0 if j['quat_lag_s']==[0.0, 0.05] else 1)"

# reference angles in radians where degrees are read: the zero point would come from them
python3 - "$dir/rec.csv" "$dir/refrad.csv" <<'PY'
import math, sys
lines = open(sys.argv[1]).read().splitlines()
names = [l for l in lines if not l.startswith('#')][0].split(',')
ref = [names.index(n) for n in ('fe_deg', 'carrying_deg', 'ps_deg')]
out = []
for l in lines:
    if l.startswith('#') or l.startswith('t,'):
        out.append(l)
        continue
    p = l.split(',')
    for i in ref:
        p[i] = repr(math.radians(float(p[i])))
    out.append(','.join(p))
open(sys.argv[2], 'w').write('\n'.join(out) + '\n')
PY
"$bin" calibrate "$dir/refrad.csv" --out "$dir/refrad.json" 2> "$dir/refrad.err" > /dev/null
check "reference angles in radians: exit 3" test $? -eq 3
check "reference angles in radians: the reason names them" grep -q "reference angles look like radians" "$dir/refrad.err"
check "reference angles in radians: no result written" test ! -e "$dir/refrad.json"
"$bin" calibrate "$dir/refrad.csv" --no-reference --out "$dir/refrad.json" > /dev/null 2>&1
check "reference angles in radians: answered with --no-reference" test $? -eq 0
"$bin" calibrate "$dir/refrad.csv" --online --out "$dir/refrad_on.json" 2> "$dir/refrad_on.err" > /dev/null
check "reference angles in radians online: exit 3" test $? -eq 3
check "reference angles in radians online: the reason names them" grep -q "reference angles look like radians" "$dir/refrad_on.err"
check "reference angles in radians online: one line" test "$(wc -l < "$dir/refrad_on.err")" -eq 1
check "reference angles in radians online: no result written" test ! -e "$dir/refrad_on.json"
"$bin" calibrate "$dir/refrad.csv" --online --no-reference --out "$dir/refrad_on.json" > /dev/null 2>&1
check "reference angles in radians online: answered with --no-reference" test $? -eq 0

# --sensor2-lag: whole samples only; on synchronized data a lag is found and named
"$bin" calibrate "$dir/rec.csv" --sensor2-lag 0.015 --out "$dir/lag.json" 2> "$dir/lag.err" > /dev/null
check "--sensor2-lag between samples: exit 2" test $? -eq 2
check "--sensor2-lag between samples: one line naming the option" test "$(grep -c -- '--sensor2-lag' "$dir/lag.err")" -eq 1
"$bin" calibrate "$dir/rec.csv" --sensor2-lag 0.02 --out "$dir/lag.json" 2> "$dir/lag.err" > /dev/null
check "--sensor2-lag on synchronized data: exit 3" test $? -eq 3
check "--sensor2-lag on synchronized data: the offset named, with the option that undoes it" grep -q -- "offset in time.*--sensor2-lag -0.020" "$dir/lag.err"
check "--sensor2-lag refused: no result written" test ! -e "$dir/lag.json"

# a vendor's export: its own column names, gyro in deg/s, accelerometer in g, earth-to-sensor
# quaternions x, y, z, w; read with one column map holding the units, or the flags
python3 - "$dir/lab.csv" "$dir/vendor.csv" <<'PY'
import csv, math, sys
rows = [r for r in csv.reader(open(sys.argv[1])) if r and not r[0].startswith('#')]
ix = {n: i for i, n in enumerate(rows[0])}
with open(sys.argv[2], 'w') as f:
    f.write('Time;' + ';'.join(f'Gyr{s}{a}' for s in 'AB' for a in 'XYZ') + ';' +
            ';'.join(f'Acc{s}{a}' for s in 'AB' for a in 'XYZ') + ';' +
            ';'.join(f'Q{s}{c}' for s in 'AB' for c in '1234') + '\n')
    for r in rows[1:]:
        g = [math.degrees(float(r[ix[f'gyr{s}_{a}']])) for s in '12' for a in 'xyz']
        acc = [float(r[ix[f'acc{s}_{a}']]) / 9.80665 for s in '12' for a in 'xyz']
        q = []
        for s in '12':
            w, x, y, z = (float(r[ix[f'quat{s}_{c}']]) for c in 'wxyz')
            q += [-x, -y, -z, w]
        f.write(';'.join(repr(v) for v in [float(r[ix['t']])] + g + acc + q) + '\n')
PY
cat > "$dir/vendor.yaml" <<'YAML'
gyro_unit: deg/s
acc_unit: g
quat_kind: passive
quat_order: xyzw
t: Time
gyr1_x: GyrAX
gyr1_y: GyrAY
gyr1_z: GyrAZ
gyr2_x: GyrBX
gyr2_y: GyrBY
gyr2_z: GyrBZ
acc1_x: AccAX
acc1_y: AccAY
acc1_z: AccAZ
acc2_x: AccBX
acc2_y: AccBY
acc2_z: AccBZ
quat1_w: QA1
quat1_x: QA2
quat1_y: QA3
quat1_z: QA4
quat2_w: QB1
quat2_x: QB2
quat2_y: QB3
quat2_z: QB4
YAML
"$bin" calibrate "$dir/lab.csv" --no-reference --out "$dir/own.json" > /dev/null
"$bin" calibrate "$dir/vendor.csv" --columns "$dir/vendor.yaml" --out "$dir/vendor.json" > /dev/null
check "vendor export with units in its column map: answered" test $? -eq 0
check "vendor export: the axes of elbowcal's own file" python3 -c "
import json,sys; a=json.load(open('$dir/own.json')); b=json.load(open('$dir/vendor.json'))
sys.exit(0 if all(abs(x-y) < 1e-4 for k in ('j1','j2') for x,y in zip(a[k],b[k])) else 1)"
"$bin" calibrate "$dir/vendor.csv" --columns "$dir/vendor.yaml" --fusion 6d --out "$dir/vendor6d.json" > /dev/null
check "vendor export fused here (acc in g converted): answered" test $? -eq 0
grep -v "_unit" "$dir/vendor.yaml" > "$dir/vendor_nounits.yaml"
"$bin" calibrate "$dir/vendor.csv" --columns "$dir/vendor_nounits.yaml" --gyro-unit deg/s --acc-unit g --out "$dir/vendor_flags.json" > /dev/null
check "vendor export with --gyro-unit and --acc-unit: the same axes" python3 -c "
import json,sys; a=json.load(open('$dir/vendor.json')); b=json.load(open('$dir/vendor_flags.json'))
sys.exit(0 if a['j1']==b['j1'] and a['j2']==b['j2'] else 1)"
"$bin" calibrate "$dir/vendor.csv" --columns "$dir/vendor_nounits.yaml" --out "$dir/vendor_rad.json" 2> "$dir/vendor_rad.err" > /dev/null
check "vendor export read as rad/s: refused naming the gyro units" grep -q "deg/s" "$dir/vendor_rad.err"
sed 's#gyro_unit: deg/s#gyro_unit: degrees#' "$dir/vendor.yaml" > "$dir/vendor_bad.yaml"
"$bin" calibrate "$dir/vendor.csv" --columns "$dir/vendor_bad.yaml" --out "$dir/vendor_bad.json" 2> "$dir/vendor_bad.err" > /dev/null
check "unknown gyro unit in a column map: exit 2" test $? -eq 2
check "unknown gyro unit: one line naming the key" test "$(grep -c "gyro_unit" "$dir/vendor_bad.err")" -eq 1
"$bin" calibrate "$dir/rec.csv" --gyro-unit deg/s --out "$dir/u.json" 2> "$dir/u.err" > /dev/null
check "--gyro-unit on elbowcal's own CSV: exit 2" test $? -eq 2
check "--gyro-unit on elbowcal's own CSV: says why" grep -q "fixed units" "$dir/u.err"

# the gyro low-pass: off, a cut-off, auto; reported in result.json
"$bin" calibrate "$dir/rec.csv" --gyro-lowpass 4 --out "$dir/lp.json" > "$dir/lp.out"
check "--gyro-lowpass 4: answered, printed and in result.json" python3 -c "
import json,sys; sys.exit(0 if json.load(open('$dir/lp.json'))['gyro_lowpass_hz'] == 4 else 1)"
check "--gyro-lowpass 4: the line" grep -q "gyro low-pass 4.00 Hz" "$dir/lp.out"
check "default on a rigid mount: not low-passed" python3 -c "
import json,sys; sys.exit(0 if json.load(open('$dir/res.json'))['gyro_lowpass_hz'] == 0 else 1)"
"$bin" calibrate "$dir/rec.csv" --gyro-lowpass 0 --out "$dir/lp0.json" 2> "$dir/lp0.err" > /dev/null
check "--gyro-lowpass 0: exit 2" test $? -eq 2
check "--gyro-lowpass 0: names the option" grep -q "gyro low-pass" "$dir/lp0.err"

# --online --angles: rows before the calibrator is ready are empty, not zeros; compare leaves them out
"$bin" calibrate "$dir/rec.csv" --online --out "$dir/on.json" --angles "$dir/on.csv" > /dev/null
check "online angles: the documented header" test "$(head -1 "$dir/on.csv")" = "t,fe_deg,carrying_deg,ps_deg,delta_deg,j1_x,j1_y,j1_z,j2_x,j2_y,j2_z,ready,fe_uncertainty_deg,ps_uncertainty_deg,axes_held"
check "online angles: rows before ready are empty" grep -q "^0,,,,,,,,,,,0,,,0$" "$dir/on.csv"
"$bin" compare "$dir/on.json" "$dir/on.csv" "$dir/rec.csv" > "$dir/on_cmp.out"
check "online angles against the reference: the rows not ready left out" grep -q "rows without an estimate (not ready) left out" "$dir/on_cmp.out"
check "online angles against the reference: FE std of the ready rows" python3 -c "
import re,sys; m=re.search(r'FE error .*std ([0-9.]+)', open('$dir/on_cmp.out').read()); sys.exit(0 if m and float(m.group(1)) < 2 else 1)"

# output paths: a symlink is written through to its target, a FIFO or device is refused (it had
# been replaced by a regular file), a legal 255-byte name works (the temporary's suffix had made
# it illegal), merge refuses to overwrite one of its shards
: > "$dir/target.json"
ln -s "$dir/target.json" "$dir/link.json"
"$bin" calibrate "$dir/rec.csv" --out "$dir/link.json" > /dev/null
check "--out a symlink: answered" test $? -eq 0
check "--out a symlink: still a symlink, its target written" test -L "$dir/link.json" -a -s "$dir/target.json"
mkfifo "$dir/fifo.json"
"$bin" calibrate "$dir/rec.csv" --out "$dir/fifo.json" 2> "$dir/fifo.err" > /dev/null
check "--out a FIFO: exit 2" test $? -eq 2
check "--out a FIFO: still a FIFO, the reason said" test -p "$dir/fifo.json" -a "$(grep -c "not a regular file" "$dir/fifo.err")" -eq 1
long=$(printf 'a%.0s' $(seq 250)).json
"$bin" calibrate "$dir/rec.csv" --out "$dir/$long" > /dev/null
check "--out a 255-byte file name: written" test -s "$dir/$long"
check "no temporaries left" test -z "$(ls -a "$dir" | grep '\.tmp$')"
mkdir -p "$dir/sh0" "$dir/sh1"
"$bin" merge "$dir/sh0" "$dir/sh1" --out "$dir/sh0" 2> "$dir/merge.err" > /dev/null
check "merge --out one of its shards: exit 2" test $? -eq 2
check "merge --out one of its shards: says so" grep -q "would overwrite the input" "$dir/merge.err"

# NaN in numeric options is an error, not a default (NaN had meant sample 0 for --zero-at and a
# lag of -9223372036854775808 samples for --sensor2-lag)
for opt in "--zero-at nan" "--sensor2-lag nan" "--window nan" "--loss-scale nan" "--max-axis-spread nan"; do
  "$bin" calibrate "$dir/rec.csv" $opt --out "$dir/nan.json" 2> "$dir/nan.err" > /dev/null
  check "$opt: exit 2" test $? -eq 2
  check "$opt: one line naming the option" test "$(grep -c -- "${opt% *}: must be a finite number" "$dir/nan.err")" -eq 1
done
check "NaN options: no result written" test ! -e "$dir/nan.json"

[ $fail -eq 0 ] && echo "cli_test: all passed"
exit $fail
