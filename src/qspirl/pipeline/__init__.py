"""The pipeline's view of the library, the top layer with :mod:`qspirl.hardware`: config, variants, provenance, CLI.

- :mod:`.config`: a config's derived values (environments, candidates, runs);
- :mod:`.variants`: the ledger's variants, one switch each; :mod:`.ledger`: the ledger's table;
- :mod:`.validation`: loading a config, its schema and the checks across sections (above both);
- :mod:`.provenance`: which library code a rule's script executes, as a digest;
- :mod:`.cli`: the ``qspirl`` command; :mod:`.configdoc`: config/README.md, generated from the schema.
"""
