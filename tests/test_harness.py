"""The harness: launch, WebGL2 and renderer recorded, the exact luminance round trip, errors."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

from harness import ChromiumNotFoundError, Harness, HarnessError, find_chromium, luminance

from .conftest import ENGINES, ROOT, photo, photo_names

pytestmark = pytest.mark.browser


PRODUCTS = {"chromium": {"Chrome", "HeadlessChrome", "Chromium"}, "firefox": {"Firefox"},
            "webkit": {"WebKitGTK"}}  # fmt: skip


@pytest.mark.engines
def test_launch_records_webgl2_renderer_and_browser(harness: Harness, engine: str) -> None:
    info = harness.info
    browser, renderer = ENGINES[engine]
    assert info.version.startswith("WebGL 2.0")
    assert info.renderer_string  # e.g. "ANGLE (Google, Vulkan 1.3.0 (SwiftShader Device ...))"
    assert info.browser == browser
    assert info.rasteriser == renderer
    assert info.chromium.split("/")[0] in PRODUCTS[browser]
    assert info.chromium.split("/")[1] == info.browser_version
    assert int(info.browser_version.split(".")[0]) >= 2
    assert info.max_texture_size >= 4096
    if browser != "webkit":  # WebKit says "Apple GPU" whatever renders (checked otherwise)
        assert renderer in info.renderer_string.lower()


def _random_images() -> list[np.ndarray]:
    rng = np.random.default_rng(7)
    ramp = np.tile(np.arange(256, dtype=np.uint8), (3, 1))
    return [
        rng.integers(0, 256, (37, 53, 3), dtype=np.uint8),  # odd sizes: no row-alignment luck
        rng.integers(0, 256, (64, 64, 4), dtype=np.uint8),  # alpha must be ignored
        np.stack([ramp, ramp[:, ::-1], np.roll(ramp, 77, axis=1)], axis=2),
        np.full((1, 1, 3), 255, np.uint8),
    ]


@pytest.mark.engines
def test_luminance_round_trip_is_exact_on_synthetic_images(harness: Harness) -> None:
    for image in _random_images():
        expected = luminance(image)
        got = harness.luminance(image)
        assert got.shape == expected.shape
        np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("name", photo_names())
def test_luminance_round_trip_is_exact_on_photos(harness: Harness, name: str) -> None:
    image = photo(name)
    got = harness.luminance(image)
    np.testing.assert_array_equal(got, luminance(image))
    # Not trivially equal: a real photo has many gray levels and the rows are not flipped.
    assert len(np.unique(got)) > 50
    assert not np.array_equal(got, got[::-1])


def _web_copy(tmp_path: Path) -> Path:
    root = tmp_path / "web"
    shutil.copytree(ROOT / "web", root, ignore=shutil.ignore_patterns("*.mp4", "*.webm"))
    return root


def test_broken_shader_reports_pass_file_and_line(tmp_path: Path) -> None:
    root = _web_copy(tmp_path)
    shader = root / "shaders" / "1-luminance" / "luminance.frag"
    lines = shader.read_text().splitlines()
    index = next(i for i, line in enumerate(lines) if "o_luma =" in line)
    lines[index] = "  o_luma = vec4(undefined_thing);"
    shader.write_text("\n".join(lines) + "\n")
    with pytest.raises(HarnessError) as caught, Harness(root=root, ready_timeout=30):
        pass
    message = str(caught.value)
    assert 'pass "luminance"' in message
    assert f"luminance.frag:{index + 1}" in message
    assert "undefined_thing" in message


def test_error_in_an_included_chunk_names_the_chunk_and_its_line(tmp_path: Path) -> None:
    # Includes are resolved in place with #line directives: the compiler's line is the chunk's.
    root = _web_copy(tmp_path)
    chunk = root / "shaders" / "1-luminance" / "luma.glsl"
    lines = chunk.read_text().splitlines()
    index = next(i for i, line in enumerate(lines) if line.startswith("int lumaAt"))
    lines.insert(index, "int broken = undefined_in_chunk;")
    chunk.write_text("\n".join(lines) + "\n")
    with pytest.raises(HarnessError) as caught, Harness(root=root, ready_timeout=30):
        pass
    message = str(caught.value)
    assert f"1-luminance/luma.glsl:{index + 1}" in message
    assert "undefined_in_chunk" in message


def test_pass_uniforms_take_the_shaders_types_and_strangers_are_errors(harness: Harness) -> None:
    # gl.js sets each uniform by its declared type (an int and an ivec2 set as floats would
    # be dropped by WebGL); with the development checks on (the harness page), an input or a
    # uniform that the pass does not declare, or a value of the wrong shape, throws.
    out = harness.evaluate(
        """async () => {
            const gl = document.createElement('canvas').getContext('webgl2');
            gl.getExtension('EXT_color_buffer_float');
            const { createPass, createTarget, createTexture, readTexture, resolveIncludes } =
                await import('./lib/gl.js');
            const body = [
                'uniform int u_n;', 'uniform ivec2 u_pair;', 'uniform float u_f;',
                'uniform float u_unused;', 'uniform sampler2D u_tex;',
                'out vec4 o;',
                'void main() {',
                '  o = vec4(float(u_n), float(u_pair.y), u_f, texelFetch(u_tex, ivec2(0), 0).x);',
                '}'].join('\\n');
            const shader = resolveIncludes('test.frag', () => body);
            const pass = createPass(gl, { name: 'test', ...shader });
            const tex = createTexture(gl, 'in', 1, 1, 'rgba32f'); // 0
            const out = createTexture(gl, 'out', 1, 1, 'rgba32f');
            const target = createTarget(gl, 'out', [out]);
            const errors = [];
            const attempt = (inputs, values) => {
                try { pass.run(target, inputs, values); } catch (e) { errors.push(e.message); }
            };
            attempt({ u_tex: tex }, { u_n: 7, u_pair: [3, -4], u_f: 0.5, u_unused: 1 });
            const value = Array.from(readTexture(gl, out));
            attempt({ u_tex: tex, u_other: tex }, {});
            attempt({ u_tex: tex }, { u_m: 1 });
            attempt({ u_tex: tex }, { u_pair: 3 });
            attempt({}, {});
            return { value, errors, glError: gl.getError() };
        }"""
    )
    assert out["value"] == [7, -4, 0.5, 0]
    assert out["glError"] == 0
    assert out["errors"] == [
        'pass "test": input "u_other" is not a sampler of test.frag',
        'pass "test": uniform "u_m" is not declared in test.frag',
        'pass "test": uniform "u_pair" (ivec2) was given number',
        'pass "test": input "u_tex" is missing',
    ]


def _processes_mentioning(text: str) -> list[int]:
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if text in cmdline:
            found.append(int(proc.name))
    return found


def test_page_that_never_becomes_ready_times_out_and_leaves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    root = tmp_path / "web"
    root.mkdir()
    (root / "never.html").write_text(
        "<!doctype html><script>window.harnessPage = {state: 'loading'};</script>"
    )
    profiles = tmp_path / "profiles"
    profiles.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(profiles))
    with pytest.raises(HarnessError, match=r"never\.html did not become ready within 2 s"):
        Harness(root=root, page="never.html", ready_timeout=2).__enter__()
    assert list(profiles.iterdir()) == [], "the temporary Chromium profile was left behind"
    assert _processes_mentioning(str(profiles)) == [], "a Chromium process was left running"


def test_missing_chromium_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ChromiumNotFoundError, match="apt-get install chromium"):
        Harness(chromium="/nonexistent/chromium")
    monkeypatch.setenv("LINEMAPS_CHROMIUM", "/nonexistent/chromium")
    with pytest.raises(ChromiumNotFoundError, match="/nonexistent/chromium"):
        find_chromium()


def test_one_browser_serves_many_images(harness: Harness) -> None:
    rng = np.random.default_rng(1)
    for size in [(10, 10), (480, 640), (10, 10), (33, 1)]:
        image = rng.integers(0, 256, (*size, 3), dtype=np.uint8)
        np.testing.assert_array_equal(harness.luminance(image), luminance(image))
