#!/usr/bin/env bash
# A newcomer's trial: fresh clone of main, a new venv, the README's two commands, timed.
# usage: benchmarks/fresh_clone.sh LABEL [busy]   (busy: beside one competing busy process)
set -u
label=$1; busy=${2:-}
dir=/tmp/fresh-$label; rm -rf $dir /tmp/venv-$label
git clone -q /work/main $dir && cd $dir
python -m venv /tmp/venv-$label && source /tmp/venv-$label/bin/activate
if [ -n "$busy" ]; then python3 -c 'while True: pass' & BUSY=$!; fi
s=$(date +%s.%N)
pip install -q -e . > /tmp/$label-pip1.log 2>&1
m=$(date +%s.%N)
snakemake --cores 2 > /tmp/$label-snake.log 2>&1; rc1=$?
e=$(date +%s.%N)
pip install -q -e '.[test]' > /tmp/$label-pip2.log 2>&1
m2=$(date +%s.%N)
python -m pytest -q > /tmp/$label-pytest.log 2>&1; rc2=$?
e2=$(date +%s.%N)
[ -n "$busy" ] && kill $BUSY
printf "%s: cmd1 %.0f s (pip %.0f, snakemake %.0f, rc %s); cmd2 %.0f s (pip %.0f, pytest %.0f, rc %s); %s\n" $label \
  $(echo "$e - $s" | bc) $(echo "$m - $s" | bc) $(echo "$e - $m" | bc) $rc1 $(echo "$e2 - $e" | bc) $(echo "$m2 - $e" | bc) $(echo "$e2 - $m2" | bc) $rc2 "$(tail -1 /tmp/$label-pytest.log)"
