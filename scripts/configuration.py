"""Load and validate the scenario configuration against the JSON schemas in ``workflow/schemas/``.

Every ``*.schema.yaml`` file there describes some top-level sections of the config (under
``properties:``); they are merged into one schema. Validation

* rejects unknown keys at every level, naming the key, where it sits and the file it came from,
  and suggesting the closest allowed key;
* fills in every ``default:`` so rules see complete sections;
* reports type and range errors with the dotted path of the value.
"""

from __future__ import annotations

import copy
import difflib
from pathlib import Path

import jsonschema
import yaml

from ccd.errors import CCDError

# libyaml's C loader where PyYAML has it (the wheels do): the schemas are read by every Snakemake
# start, twice per SLURM job
_SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

SCHEMA_DIR = Path(__file__).resolve().parent.parent / "workflow" / "schemas"


def load_schema(schema_dir: Path = SCHEMA_DIR) -> dict:
    """Merge the top-level ``properties`` of every schema file into one object schema."""
    merged = {"type": "object", "additionalProperties": False, "properties": {}, "required": []}
    files = sorted(Path(schema_dir).glob("*.schema.yaml"))
    if not files:
        raise CCDError(schema_dir, "no *.schema.yaml files found")
    for f in files:
        part = yaml.load(f.read_text(), Loader=_SafeLoader)
        for key, sub in part.get("properties", {}).items():
            if key in merged["properties"]:
                raise CCDError(f, f"top-level key {key!r} is defined by two schema files")
            merged["properties"][key] = sub
        merged["required"] += part.get("required", [])
    return merged


def _with_defaults(validator_class):
    validate_props = validator_class.VALIDATORS["properties"]

    def set_defaults(validator, properties, instance, schema):
        if isinstance(instance, dict):
            for prop, sub in properties.items():
                if "default" in sub and prop not in instance:
                    instance[prop] = copy.deepcopy(sub["default"])
        yield from validate_props(validator, properties, instance, schema)

    return jsonschema.validators.extend(validator_class, {"properties": set_defaults})


_Validator = _with_defaults(jsonschema.Draft202012Validator)


def _describe(error: jsonschema.ValidationError, source: str) -> CCDError:
    where = ".".join(str(p) for p in error.absolute_path) or "<top level>"
    if error.validator == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        extra = sorted(set(error.instance) - set(allowed))
        bad = extra[0] if extra else "?"
        close = difflib.get_close_matches(bad, allowed, n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        return CCDError(source, f"unknown key {bad!r} in {where}",
                        fix=f"{hint}allowed keys there: {allowed}")
    return CCDError(source, f"invalid value at {where}: {error.message}",
                    fix=error.schema.get("description", "see workflow/schemas/"))


def _holder(files, keys: list) -> str | None:
    """The last of the YAML ``files`` (later ones override earlier) that sets the key path ``keys``,
    with the line it is on: ``"path, line N"``; None when no file sets it."""
    found = None
    for f in files:
        try:
            node = yaml.compose(Path(f).read_text())
        except (OSError, yaml.YAMLError):
            continue
        for k in keys:
            if isinstance(node, yaml.MappingNode):
                node = next((v for kn, v in node.value if kn.value == str(k)), None)
            elif isinstance(node, yaml.SequenceNode) and isinstance(k, int) and k < len(node.value):
                node = node.value[k]
            else:
                node = None
            if node is None:
                break
        if node is not None:
            found = f"{f}, line {node.start_mark.line + 1}"
    return found


def validate_config(config: dict, source: str = "config", schema: dict | None = None,
                    files=()) -> dict:
    """Validate ``config`` in place (defaults filled) and return it; raise :class:`CCDError`.

    ``files``: the YAML files the config was read from; the error then names the one (and the
    line) that holds the offending key, or says it came from ``--config`` or the defaults."""
    schema = schema or load_schema()
    validator = _Validator(schema)
    errors = sorted(validator.iter_errors(config), key=lambda e: (len(e.absolute_path), e.path))
    if errors:
        error = errors[0]
        if files:
            keys = list(error.absolute_path)
            if error.validator == "additionalProperties":
                extra = sorted(set(error.instance) - set(error.schema.get("properties", {})))
                keys += extra[:1]
            source = _holder([str(f) for f in files], keys) or (
                f"--config on the command line (not in {', '.join(str(f) for f in files)})")
        raise _describe(error, source)
    return config


def read_yaml(path: Path):
    """A YAML file's content ({} when empty); a file that cannot be read or is not YAML is a
    :class:`CCDError` naming the file and the line and column of the fault."""
    try:
        return yaml.load(path.read_text(), Loader=_SafeLoader) or {}
    except OSError as exc:
        raise CCDError(path, f"cannot be read ({exc.strerror})", fix="check the path") from exc
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else None
        problem = getattr(exc, "problem", None) or str(exc)
        raise CCDError(path, f"not valid YAML ({problem})", record=where,
                       fix="mind the indentation (spaces, no tabs) and close every [ { and quote"
                       ) from exc


def load_config(path, overrides: dict | None = None) -> dict:
    """Read a YAML config file, apply ``overrides`` (deep-merged) and validate it."""
    path = Path(path)
    config = read_yaml(path)
    if overrides:
        deep_update(config, overrides)
    return validate_config(config, source=str(path))


def deep_update(base: dict, new: dict) -> dict:
    for k, v in new.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            deep_update(base[k], v)
        else:
            base[k] = v
    return base


def check_files(paths: list[str]) -> dict:
    """Read config files as ``snakemake --configfile A B ...`` would (config/config.yaml first, then
    each in order, later keys winning) and validate the merged config. A file that is not YAML is
    named with the line and column of the fault, which Snakemake's own loader does not give ("Config
    file is not valid JSON or YAML")."""
    merged: dict = {}
    for p in paths:
        path = Path(p)
        part = read_yaml(path)
        if not isinstance(part, dict):
            raise CCDError(path, f"holds a {type(part).__name__}, not a mapping of config sections",
                           fix="write `section: {key: value}` at the top level")
        deep_update(merged, part)
    return validate_config(merged, source=", ".join(paths), files=[Path(p) for p in paths])


def main(argv: list[str] | None = None) -> int:
    """``python -m scripts.configuration [FILE ...]``: check the config files of a run (defaults to
    config/config.yaml; the repository's default config is always read first)."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(prog="python -m scripts.configuration", description=main.__doc__)
    ap.add_argument("files", nargs="*", help="--configfile files, in the order given to snakemake")
    args = ap.parse_args(argv)
    default = str(SCHEMA_DIR.parent.parent / "config" / "config.yaml")
    files = [default] + [f for f in args.files if Path(f).resolve() != Path(default).resolve()]
    try:
        check_files(files)
    except CCDError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"ok: {', '.join(files)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
