# Shared by the process-level tests that compare a run with an uninterrupted one (sourced; needs
# TP, DIR and a fail() function): the rows compared and the comparison.
q() { "$TP" sql --csv "$1" "$2" | tail -n +2; }

# Timing keys differ between runs; everything else must be replayed exactly.
VALUES="SELECT iter, key, printf('%.17g', value) FROM metrics WHERE run = 1 AND key NOT LIKE '%seconds%' AND key NOT LIKE '%per_s%' ORDER BY iter, key"
# info compared key by key: databases written before its keys were stored sorted have them in
# Lua's table order, which differs between processes.
EPISODES="SELECT iter, instance, printf('%.17g', ret), length, printf('%.17g', score), success, (SELECT group_concat(key || '=' || value, ';') FROM (SELECT key, value FROM json_each(e.info) ORDER BY key)) FROM episodes e WHERE run = 1 ORDER BY iter, instance, id"

# same_rows REF_DB DB: every metric row (timing keys aside) and every episode row of run 1 equal.
same_rows() {
  for what in VALUES EPISODES; do
    eval "sql=\$$what"
    q "$1" "$sql" > "$DIR/ref.$what"
    q "$2" "$sql" > "$DIR/run.$what"
    [ -s "$DIR/ref.$what" ] || fail "the uninterrupted run logged no $what"
    cmp -s "$DIR/ref.$what" "$DIR/run.$what" ||
      fail "$what differ from the uninterrupted run: $(diff "$DIR/ref.$what" "$DIR/run.$what" | head -n 4)"
  done
}
