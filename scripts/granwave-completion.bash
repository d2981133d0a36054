# bash completion for granwave (installed as share/bash-completion/completions/granwave; or
# `source scripts/granwave-completion.bash`). The subcommands and each one's options are read
# from the binary's own help text when first asked for, so the completion cannot drift from
# the code; values are offered for the options that take one of a few words, files elsewhere.
_granwave_words() {  # $1: the help text; prints its option names
  sed -n 's/^ *\(-[a-zA-Z],\)\{0,1\}\(--[a-z][a-z0-9-]*\).*/\2/p' <<< "$1"
}
_granwave() {
  local cur=${COMP_WORDS[COMP_CWORD]} prev=${COMP_WORDS[COMP_CWORD-1]} gw=${COMP_WORDS[0]}
  COMPREPLY=()
  if [[ -z ${_granwave_subs-} ]]; then
    _granwave_subs=$("$gw" --help 2> /dev/null | sed -n '/^Subcommands:/,$p' | awk 'NR > 1 && NF {print $1}')
  fi
  if ((COMP_CWORD == 1)); then
    mapfile -t COMPREPLY < <(compgen -W "$_granwave_subs help --help --version" -- "$cur")
    return
  fi
  local sub=${COMP_WORDS[1]}
  if [[ $sub == help ]]; then
    ((COMP_CWORD == 2)) && mapfile -t COMPREPLY < <(compgen -W "$_granwave_subs" -- "$cur")
    return
  fi
  case $prev in
    --engine) mapfile -t COMPREPLY < <(compgen -W "granwave lammps" -- "$cur"); return ;;
    --method) mapfile -t COMPREPLY < <(compgen -W "time frequency" -- "$cur"); return ;;
    --model) mapfile -t COMPREPLY < <(compgen -W "plane two-wave" -- "$cur"); return ;;
    --threads | --jobs | --steps | --blocks | --discard-periods | --nx | --nz | --mode | --period-steps | \
      --windows-per-period | --omega | --kn | --density | --start-step | --c | --D | --k | --width-d | --shard)
      return ;;  # a number: nothing to offer
    --out | --packing-cache) mapfile -t COMPREPLY < <(compgen -d -- "$cur"); return ;;
  esac
  if [[ $cur == -* ]]; then
    local var=_granwave_opts_${sub//-/_}
    if [[ -z ${!var-} ]]; then
      printf -v "$var" '%s' "$(_granwave_words "$("$gw" "$sub" --help 2> /dev/null)")"
    fi
    mapfile -t COMPREPLY < <(compgen -W "${!var}" -- "$cur")
    return
  fi
  mapfile -t COMPREPLY < <(compgen -f -- "$cur")
}
complete -o filenames -F _granwave granwave
