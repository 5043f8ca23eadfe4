# @package _global_
# The true poses placed as the demo's semantic frames say (no prediction): checks the harness and
# bounds what a perfect prediction gets under the success criterion
eval:
  method: oracle
