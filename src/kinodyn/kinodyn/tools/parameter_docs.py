# SPDX-License-Identifier: Apache-2.0
"""
The parameter tables of the nodes' pages in docs/ and config/*.yaml, generated.

The declarations (:mod:`kinodyn.nodes.rrp_parameters`, :mod:`kinodyn.nodes.ppr_parameters`,
:mod:`kinodyn.nodes.urdf_parameters`: urdf_dynamics and urdf_sim,
:mod:`kinodyn.nodes.urdf_ik_parameters`) are the one source of every parameter's name, default,
description, range and read-only flag. Run
``python -m kinodyn.tools.parameter_docs --write`` in the workspace root after changing one; the
test suite fails while docs/ or config/ differ from what this module generates.
"""
import argparse
import math
from pathlib import Path
import re
import sys
import textwrap
from typing import Dict, NamedTuple, Sequence, Tuple

from kinodyn.nodes import ppr_parameters, rrp_parameters, urdf_ik_parameters, urdf_parameters
from kinodyn.ros.parameters import ParameterSpec

WIDTH = 99


class Section(NamedTuple):
    """One section of a parameter file: its key and the parameters it sets."""

    key: str
    comment: str
    specs: Sequence[ParameterSpec]


class ParameterFile(NamedTuple):
    """A file of config/: the comment lines at its top and its sections."""

    name: str
    header: str
    sections: Sequence[Section]


def _not_given_in_files(specs: Sequence[ParameterSpec]) -> Tuple[ParameterSpec, ...]:
    """Return the specs but robot_description and joint_names (given per arm, not in a file)."""
    return tuple(spec for spec in specs if spec.name not in ('robot_description', 'joint_names'))


def _own(specs: Sequence[ParameterSpec]) -> Tuple[ParameterSpec, ...]:
    """Return the specs that are not the PPR arm's shared ones."""
    return tuple(spec for spec in specs if spec not in ppr_parameters.ARM_PARAMETERS)


# -p reads its value as YAML: a real description's comments (': ') break it.
REAL_URDF = ('A description whose comments hold ": " (as xacro writes them) goes in a second '
             '--params-file instead (docs/urdf_ik.md, "Starting it").\n')

FILES = (
    ParameterFile('rrp_ik.yaml', (
        'Parameters of the RRP inverse-kinematics node (executable rrp_ik_node, node name '
        'rrp_ik). SI units: metres and radians. Start with:\n'
        '  rrp_ik_node --ros-args --params-file config/rrp_ik.yaml\n'
        'Generated from the declarations: python -m kinodyn.tools.parameter_docs --write'), (
        Section('/**', '"/**" matches the node in any namespace; a node-specific section '
                '("/**/rrp_ik") would win over command-line -p values, which rcl treats as "/**" '
                'too, so there is none.', rrp_parameters.PARAMETERS),
    )),
    ParameterFile('ppr_dynamics.yaml', (
        "Parameters of the PPR arm's nodes: ppr_dynamics (executable ppr_dynamics_node) and the "
        'simulator ppr_sim (executable ppr_sim_node). SI units: kg, m, s, rad. Start with:\n'
        '  ppr_dynamics_node --ros-args --params-file config/ppr_dynamics.yaml\n'
        '  ppr_sim_node --ros-args --params-file config/ppr_dynamics.yaml\n'
        'Write floats as floats (1.0, not 1): the parameters are declared as doubles and an '
        'integer value is refused.\n'
        'Generated from the declarations: python -m kinodyn.tools.parameter_docs --write'), (
        Section('/**', 'One "/**" section for both nodes (each takes the parameters it '
                'declares): a node-specific section ("/**/ppr_sim") would win over command-line '
                '-p values, which rcl treats as "/**" too.', ()),
        Section('/**', 'The arm itself (one source of truth for both nodes), its description and '
                'the diagnostics.',
                ppr_parameters.ARM_PARAMETERS),
        Section('/**', 'ppr_dynamics only.', _own(ppr_parameters.DYNAMICS_PARAMETERS)),
        Section('/**', 'ppr_sim only.', _own(ppr_parameters.SIM_PARAMETERS)),
    )),
    ParameterFile('urdf_dynamics.yaml', (
        'Parameters of the URDF dynamics node (executable urdf_dynamics_node, node name '
        'urdf_dynamics). SI units. robot_description (required) and joint_names (default: the '
        "model's order) are given on the command line or by a launch file, e.g.:\n"
        '  urdf_dynamics_node --ros-args --params-file FILE -p robot_description:="$(cat '
        'arm.urdf)"\n'
        + REAL_URDF +
        'Generated from the declarations: python -m kinodyn.tools.parameter_docs --write'), (
        Section('/**', '"/**" matches the node in any namespace; a node-specific section '
                '("/**/urdf_dynamics") would win over command-line -p values, which rcl treats '
                'as "/**" too, so there is none.',
                _not_given_in_files(urdf_parameters.PARAMETERS)),
    )),
    ParameterFile('urdf_sim.yaml', (
        'Parameters of the simulator of any arm (executable urdf_sim_node, node name urdf_sim). '
        "SI units. robot_description (required) and joint_names (default: the model's order) "
        'are given on the command line or by a launch file, e.g.:\n'
        '  urdf_sim_node --ros-args --params-file config/urdf_sim.yaml -p '
        'robot_description:="$(cat arm.urdf)"\n'
        + REAL_URDF +
        'Generated from the declarations: python -m kinodyn.tools.parameter_docs --write'), (
        Section('/**', '"/**" matches the node in any namespace; a node-specific section '
                '("/**/urdf_sim") would win over command-line -p values, which rcl treats as '
                '"/**" too, so there is none.',
                _not_given_in_files(urdf_parameters.SIM_PARAMETERS)),
    )),
    ParameterFile('urdf_ik.yaml', (
        'Parameters of the URDF inverse-kinematics node (executable urdf_ik_node, node name '
        'urdf_ik). SI units: metres and radians. robot_description and tip_link (both '
        'required) are given by a second parameter file (the comments of a URDF hold ": ", '
        'which -p name:=value cannot take) or a launch file, e.g.:\n'
        '  urdf_ik_node --ros-args --params-file FILE --params-file arm.yaml\n'
        '(docs/urdf_ik.md, "Starting it", writes arm.yaml)\n'
        'Generated from the declarations: python -m kinodyn.tools.parameter_docs --write'), (
        Section('/**', '"/**" matches the node in any namespace; a node-specific section '
                '("/**/urdf_ik") would win over command-line -p values, which rcl treats '
                'as "/**" too, so there is none.',
                tuple(spec for spec in urdf_ik_parameters.PARAMETERS
                      if spec.name not in ('robot_description', 'tip_link'))),
    )),
)

# The tables: each between <!-- parameters NAME --> and <!-- end parameters NAME --> in its page.
TABLES: Dict[str, Sequence[ParameterSpec]] = {
    'rrp_ik': rrp_parameters.PARAMETERS,
    'ppr_arm': ppr_parameters.ARM_PARAMETERS,
    'ppr_dynamics': _own(ppr_parameters.DYNAMICS_PARAMETERS),
    'ppr_sim': _own(ppr_parameters.SIM_PARAMETERS),
    'urdf_dynamics': urdf_parameters.PARAMETERS,
    'urdf_ik': urdf_ik_parameters.PARAMETERS,
    'urdf_sim': urdf_parameters.SIM_PARAMETERS,
}

# The page of each table, relative to the workspace root: the node's page in docs/ (the PPR
# arm's parameters, which ppr_dynamics and ppr_sim share, on ppr_dynamics's page).
PAGES: Dict[str, str] = {
    'rrp_ik': 'docs/rrp_ik.md',
    'ppr_arm': 'docs/ppr_dynamics.md',
    'ppr_dynamics': 'docs/ppr_dynamics.md',
    'ppr_sim': 'docs/ppr_sim.md',
    'urdf_dynamics': 'docs/urdf_dynamics.md',
    'urdf_ik': 'docs/urdf_ik.md',
    'urdf_sim': 'docs/urdf_sim.md',
}


def yaml_value(value) -> str:
    """Return ``value`` as a YAML flow scalar or sequence that rcl reads back with its type."""
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(yaml_value(v) for v in value) + ']'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if value == '':
        return "''"
    if isinstance(value, float):
        if math.isinf(value):
            return '.inf' if value > 0 else '-.inf'
        text = repr(value)
        mantissa, _, exponent = text.partition('e')
        if '.' not in mantissa:                # 1e-09 would be read as a string
            mantissa += '.0'
        return mantissa + ('e' + exponent if exponent else '')
    return str(value)


def readme_value(value) -> str:
    """Return ``value`` for a Markdown table (±π and ±∞ spelt out)."""
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(readme_value(v) for v in value) + ']'
    if isinstance(value, float):
        for number, text in ((math.pi, 'π'), (math.inf, '∞')):
            if value == number:
                return text
            if value == -number:
                return '−' + text
        return repr(value)
    return str(value)


def meaning(spec: ParameterSpec) -> str:
    """Return the description of ``spec`` with its constraints and read-only flag."""
    text = spec.description
    if spec.constraints:
        text += f' Valid: {spec.constraints}.'
    if spec.read_only:
        text += ' Read-only (start-up only).'
    return text


def markdown_table(specs: Sequence[ParameterSpec]) -> str:
    """Return the Markdown table of ``specs``: parameter, default, meaning."""
    rows = ['| parameter | default | meaning |', '|---|---|---|']
    rows += [f'| `{spec.name}` | '
             + ('(required)' if spec.required else readme_value(spec.default)) + ' | '
             + meaning(spec).replace('|', '\\|') + ' |' for spec in specs]
    return '\n'.join(rows)


def _comment(text: str, indent: str = '') -> list:
    """Return ``text`` as wrapped YAML comment lines (its own line breaks kept)."""
    lines = []
    for paragraph in text.split('\n'):
        lead = len(paragraph) - len(paragraph.lstrip())
        lines += textwrap.wrap(paragraph.lstrip(), WIDTH - len(indent) - 2,
                               initial_indent=' ' * lead, subsequent_indent=' ' * lead,
                               break_on_hyphens=False) or ['']
    return [f'{indent}# {line}'.rstrip() for line in lines]


def parameter_file(spec: ParameterFile) -> str:
    """Return the text of a config/ file."""
    lines = _comment(spec.header)
    previous = None
    for section in spec.sections:
        lines.append('')
        if section.key == previous:         # the same mapping, continued under a comment
            lines += _comment(section.comment, '    ')
        else:
            lines += _comment(section.comment) if section.comment else []
            lines += [f'{section.key}:', '  ros__parameters:']
        previous = section.key
        for parameter in section.specs:
            lines += _comment(meaning(parameter), '    ')
            lines.append(f'    {parameter.name}: {yaml_value(parameter.default)}')
    return '\n'.join(lines) + '\n'


def page(text: str, page_name: str) -> str:
    """Return the text of the page ``page_name`` (a PAGES value) with its tables regenerated."""
    for name, specs in TABLES.items():
        if name not in PAGES:
            raise ValueError(f'parameter table {name!r} has no page: add it to PAGES')
        if PAGES[name] != page_name:
            continue
        pattern = re.compile(rf'(<!-- parameters {name} -->\n)(?:.*?\n)?(<!-- end parameters '
                             rf'{name} -->)', re.DOTALL)
        if not pattern.search(text):
            raise ValueError(f'{page_name} has no <!-- parameters {name} --> block')
        text = pattern.sub(lambda m: m.group(1) + markdown_table(specs) + '\n' + m.group(2),
                           text)
    return text


def generated(root: Path) -> Dict[Path, str]:
    """Return every generated file under the workspace ``root``, with its text."""
    files = {root / 'config' / spec.name: parameter_file(spec) for spec in FILES}
    for page_name in sorted(set(PAGES.values())):
        files[root / page_name] = page((root / page_name).read_text(), page_name)
    return files


def main(argv=None) -> int:
    """Check (default) or --write the generated files; exit code 1 when they differ."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--root', type=Path, default=Path.cwd(), help='workspace root')
    parser.add_argument('--write', action='store_true', help='rewrite the files')
    options = parser.parse_args(argv)
    stale = [path for path, text in generated(options.root).items()
             if not path.is_file() or path.read_text() != text]
    if options.write:
        for path, text in generated(options.root).items():
            path.write_text(text)
        written = ': ' + ', '.join(map(str, stale)) if stale else ''
        print(f'wrote {len(stale)} file(s){written}')
        return 0
    for path in stale:
        print(f'{path} differs from the parameter declarations', file=sys.stderr)
    return 1 if stale else 0


if __name__ == '__main__':
    sys.exit(main())
