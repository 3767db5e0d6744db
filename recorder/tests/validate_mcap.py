"""Reads an MCAP file with the Python `mcap` package (a reader independent of
the Rust crate that wrote it) and validates every message against its
channel's JSON Schema with `jsonschema`.

Usage: validate_mcap.py FILE.mcap
Prints one JSON object: {"messages": {topic: count}, "schemas": {topic: name},
"invalid": [...], "no_schema": [...]}. Exits 1 if any message is invalid or
any channel lacks a schema.
"""
import json
import sys

import jsonschema
from mcap.reader import make_reader


def main(path):
    counts, schema_names, invalid, no_schema = {}, {}, [], []
    validators = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            if schema is None or schema.encoding != "jsonschema" or not schema.data:
                no_schema.append(channel.topic)
                continue
            schema_names[channel.topic] = schema.name
            document = json.loads(schema.data)
            cls = jsonschema.validators.validator_for(document)
            cls.check_schema(document)
            validators[channel.id] = cls(document)
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            validator = validators.get(channel.id)
            if validator is None:
                continue
            try:
                value = json.loads(message.data)
            except ValueError as error:
                invalid.append({"topic": channel.topic, "sequence": message.sequence, "error": str(error)})
                continue
            for error in validator.iter_errors(value):
                if len(invalid) < 20:
                    invalid.append({"topic": channel.topic, "sequence": message.sequence,
                                    "path": list(error.absolute_path), "error": error.message})
    print(json.dumps({"messages": counts, "schemas": schema_names, "invalid": invalid, "no_schema": no_schema}))
    return 1 if invalid or no_schema else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
