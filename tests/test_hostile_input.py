"""Bad input: each case ends in a LoadError with a located, readable message, reads no other file,
and is refused before it can cost time or memory (sizes are checked before reading, DOCTYPEs before
entities, depth as it grows)."""

from __future__ import annotations

import os
import sys

import pytest

from bt_interp import formats
from bt_interp.core.errors import LoadError
from bt_interp.formats import limits

# -- an audit hook that records every file opened and every socket used while `watching` -------
_events: list[tuple[str, tuple]] = []
_watching = [False]


def _audit(event: str, args: tuple) -> None:
    if _watching[0] and (event == "open" or event.startswith("socket.")):
        _events.append((event, args))


sys.addaudithook(_audit)


class Watch:
    def __enter__(self):
        _events.clear()
        _watching[0] = True
        return self

    def __exit__(self, *exc):
        _watching[0] = False

    @property
    def opened(self) -> list[str]:
        return [str(a[0]) for e, a in _events if e == "open"]

    @property
    def sockets(self) -> list[str]:
        return [e for e, _ in _events if e.startswith("socket.")]


def refused(data, path=None, format=None):
    """The LoadError raised for `data`; checks that it is readable and located."""
    with pytest.raises(LoadError) as info:
        formats.parse(data, path=path, format=format)
    err = info.value
    text = err.format()
    assert "Traceback" not in text
    for d in err.diagnostics:
        assert d.loc is not None
    return err


def located(err, line, col=None, code=None):
    d = err.diagnostics[0]
    assert d.loc.line == line, err.format()
    if col is not None:
        assert d.loc.col == col, err.format()
    if code is not None:
        assert d.code == code, err.format()
    return d


def test_malformed_xml():
    err = refused(b'<root BTCPP_format="4">\n  <BehaviorTree ID="T">\n    <A x="1" x="2"/>\n', format="xml")
    d = located(err, 3, 14, "xml-syntax")
    assert d.message == "malformed XML: duplicate attribute"
    assert err.format().startswith("<string>:3:14: error: malformed XML: duplicate attribute\n"
                                   '        <A x="1" x="2"/>\n')


def test_malformed_yaml():
    err = refused("trees:\n  T:\n    A: [1, 2\n  B: x\n", format="yaml")
    d = located(err, 4, 4, "yaml-syntax")
    assert d.message == "malformed YAML: did not find expected ',' or ']' (while parsing a flow sequence)"


def test_binary_garbage():
    garbage = bytes(range(256)) * 4
    err = refused(b"<root>" + garbage, format="xml")
    d = located(err, 1, 7, "binary")
    assert "binary file" in d.message
    err = refused(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", path="image.yaml")
    assert err.diagnostics[0].code in ("binary", "encoding")


def test_latin1_bytes():
    data = '<root BTCPP_format="4">\n  <BehaviorTree ID="Tauchgang">\n    <Say text="Größe"/>\n'.encode("latin-1")
    err = refused(data, format="xml")
    d = located(err, 3, 18, "encoding")
    assert d.message == "invalid UTF-8 byte 0xf6 (tree files must be UTF-8)"
    assert "Latin-1" in d.hint


@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-le", "utf-16-be", "utf-32"])
def test_utf16_and_utf32_with_and_without_bom(encoding):
    data = '<root BTCPP_format="4"><BehaviorTree ID="T"><A/></BehaviorTree></root>'.encode(encoding)
    err = refused(data, path="t.xml")
    d = located(err, 1, 1, "encoding")
    assert "UTF-8" in d.message and d.hint.startswith("re-save")


def test_declared_non_utf8_encoding():
    err = refused(b'<?xml version="1.0" encoding="ISO-8859-1"?>\n<root/>', format="xml")
    d = located(err, 1, 31, "encoding")
    assert d.message == 'the XML declaration says encoding="ISO-8859-1"; tree files must be UTF-8'


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
 <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
 <!ENTITY lol5 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
 <!ENTITY lol6 "&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;">
 <!ENTITY lol7 "&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;">
 <!ENTITY lol8 "&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;">
 <!ENTITY lol9 "&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;">
]>
<root BTCPP_format="4"><BehaviorTree ID="T"><Say text="&lol9;"/></BehaviorTree></root>
"""


def test_billion_laughs_is_refused_at_the_doctype():
    err = refused(BILLION_LAUGHS, format="xml")
    d = located(err, 2, 1, "doctype")
    assert d.message == "DOCTYPE declarations are not allowed in tree files"
    assert len(err.diagnostics) == 1


def test_xxe_file_entity_reads_no_file(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP SECRET")
    tree = tmp_path / "evil.xml"
    tree.write_text(f'<?xml version="1.0"?>\n<!DOCTYPE root [<!ENTITY xxe SYSTEM "file://{secret}">]>\n'
                    '<root BTCPP_format="4"><BehaviorTree ID="T"><Say text="&xxe;"/></BehaviorTree></root>\n')
    with Watch() as w, pytest.raises(LoadError) as info:
        formats.load_file(str(tree))
    assert "TOP SECRET" not in info.value.format()
    assert [os.path.realpath(p) for p in w.opened] == [os.path.realpath(tree)]
    located(info.value, 2, 1, "doctype")


def test_xxe_network_entity_opens_no_socket():
    text = ('<!DOCTYPE root [<!ENTITY xxe SYSTEM "http://127.0.0.1:9/evil.dtd">]>\n'
            '<root BTCPP_format="4"><BehaviorTree ID="T"><Say text="&xxe;"/></BehaviorTree></root>')
    with Watch() as w:
        err = refused(text, format="xml")
    assert w.sockets == [] and w.opened == []
    located(err, 1, 1, "doctype")
    # a parameter entity pointing at the network, without any other markup
    with Watch() as w:
        err = refused('<!DOCTYPE r SYSTEM "http://127.0.0.1:9/x.dtd"><root/>', format="xml")
    assert w.sockets == [] and err.diagnostics[0].code == "doctype"


def test_any_doctype_is_refused():
    err = refused('<?xml version="1.0"?>\n<!DOCTYPE root>\n<root BTCPP_format="4"/>', path="t.xml")
    d = located(err, 2, 1, "doctype")
    assert "never need one" in d.hint


def test_undeclared_entity_reference():
    err = refused('<root BTCPP_format="4">\n<BehaviorTree ID="T"><Say text="&nbsp;"/></BehaviorTree></root>',
                  format="xml")
    d = located(err, 2, code="xml-syntax")
    assert d.message == "malformed XML: undefined entity"


YAML_BOMB = """a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]
b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]
c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]
d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]
e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]
f: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]
g: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]
h: &h [*g,*g,*g,*g,*g,*g,*g,*g,*g]
i: &i [*h,*h,*h,*h,*h,*h,*h,*h,*h]
"""


def test_yaml_alias_bomb_is_refused_at_the_first_anchor():
    err = refused(YAML_BOMB, format="yaml")
    d = located(err, 1, 4, "yaml-alias")
    assert d.message == "YAML anchors (&a) are not allowed in tree files"


def test_yaml_alias_without_anchor_and_tags():
    err = refused("trees:\n  T: *x\n", format="yaml")
    assert err.diagnostics[0].code in ("yaml-alias", "yaml-syntax")
    err = refused("trees:\n  T: !!python/object/apply:os.system [echo hi]\n", format="yaml")
    d = located(err, 2, 6, "yaml-tag")
    assert "tag:yaml.org,2002:python/object/apply:os.system" in d.message


def test_second_yaml_document():
    err = refused("trees: {T: {A: null}}\n---\ntrees: {}\n", format="yaml")
    located(err, 2, 1, "yaml-documents")


def test_deep_xml_nesting_hits_the_depth_limit():
    n = 100_000
    text = '<root BTCPP_format="4"><BehaviorTree ID="T">' + "<Inverter>" * n + "<A/>" + "</Inverter>" * n
    err = refused(text + "</BehaviorTree></root>", format="xml")
    d = located(err, 1, code="depth-limit")
    assert d.message == f"nodes are nested more than {limits.MAX_DEPTH} levels deep"
    assert d.hint == "split the tree into SubTrees"


def test_deep_yaml_nesting_hits_the_depth_limit():
    n = 100_000
    err = refused("trees: " + "[" * n + "]" * n + "\n", format="yaml")
    d = located(err, 1, code="depth-limit")
    assert d.message == f"mappings and lists are nested more than {limits.MAX_YAML_NESTING} levels deep"


def test_50_mb_file_is_refused_before_reading(tmp_path):
    big = tmp_path / "big.xml"
    with open(big, "wb") as fh:  # sparse: the size is there, the bytes are not
        fh.truncate(50 * 1024 * 1024)
    with Watch() as w, pytest.raises(LoadError) as info:
        formats.load_file(str(big))
    assert w.opened == []  # refused from its size alone
    d = info.value.diagnostics[0]
    assert d.code == "size-limit" and d.loc.file == str(big)
    assert d.message.startswith("file is too large (52.4 MB;")


def test_50_mb_text_is_refused_before_parsing():
    data = b"<root>" + b" " * (50 * 1024 * 1024)
    err = refused(data, format="xml")
    assert err.diagnostics[0].code == "size-limit"
    err = refused(data.decode(), format="yaml")
    assert err.diagnostics[0].code == "size-limit"


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_special_files_are_not_read():
    with pytest.raises(LoadError) as info:
        formats.load_file("/dev/zero")
    assert info.value.diagnostics[0].message == "/dev/zero is not a regular file"


def test_empty_and_whitespace_files():
    assert refused(b"", format="xml").diagnostics[0].code == "empty"
    assert refused("  \n\n", format="yaml").diagnostics[0].code == "empty"
