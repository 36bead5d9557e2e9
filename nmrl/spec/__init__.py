"""The reward spec language: parsing, reference semantics, compilation to DFAs.

Examples
--------
>>> from nmrl.spec import parse_spec
>>> spec = parse_spec('''
... alphabet propositions { coffee_asked coffee_served }
... reward coffee = 5 ppltl { coffee_served & Y (!coffee_served S coffee_asked) }
... ''')
>>> reward = spec.rewards["coffee"]
>>> reward.paid([{"coffee_asked"}, set(), {"coffee_served"}])
True
>>> reward.paid([{"coffee_asked"}, {"coffee_served"}, {"coffee_served"}])
False
"""

from nmrl.spec import ast
from nmrl.spec.compile import compile_body, compile_ltlf, compile_ppltl, compile_regex
from nmrl.spec.hoa import hoa_text, load_hoa, parse_hoa
from nmrl.spec.machine_file import (
    check_machine_syntax,
    is_machine_text,
    load_machine,
    machine_path,
    machine_text,
    names_machine,
    parse_machine,
)
from nmrl.spec.nmr_machine import is_nmr_machine_text, nmr_machine_text, parse_nmr_machine
from nmrl.spec.parser import KEYWORDS, parse_body
from nmrl.spec.semantics import in_language, ltlf_holds, paid_steps, ppltl_holds, regex_matches
from nmrl.spec.specfile import Reward, Spec, builtin_specs, load_spec, parse_spec, resolve_spec

__all__ = [
    "KEYWORDS",
    "Reward",
    "Spec",
    "ast",
    "builtin_specs",
    "check_machine_syntax",
    "compile_body",
    "compile_ltlf",
    "compile_ppltl",
    "compile_regex",
    "hoa_text",
    "in_language",
    "is_machine_text",
    "is_nmr_machine_text",
    "load_hoa",
    "load_machine",
    "load_spec",
    "ltlf_holds",
    "machine_path",
    "machine_text",
    "names_machine",
    "nmr_machine_text",
    "paid_steps",
    "parse_body",
    "parse_hoa",
    "parse_machine",
    "parse_nmr_machine",
    "parse_spec",
    "ppltl_holds",
    "regex_matches",
    "resolve_spec",
]
