import shutil

import pytest
from conftest import BUTTERFLIES, FACES, ROOT

from intrashape.sheet import SampleSheet, SheetError

DAMAGED = "results/damaged/{sample}.{ext}"  # the pattern of rules/common.smk

SCHEMA = str(ROOT / "schemas" / "samples.schema.yaml")


def write_sheet(tmp_path, rows, header="sample\tpath"):
    path = tmp_path / "samples.tsv"
    path.write_text("\n".join([header] + ["\t".join(map(str, r)) for r in rows]) + "\n")
    return path


def face_rows(n=4):
    return [(p.stem, p) for p in sorted(FACES.glob("*.ply"))[:n]]


def test_valid_sheet_resolves_paths_dim_and_template(tmp_path):
    shutil.copy(FACES / "f18.ply", tmp_path / "a.ply")
    rows = [("a", "a.ply")] + face_rows(3)
    sheet = SampleSheet.from_tsv(write_sheet(tmp_path, rows), schema=SCHEMA, damaged=["a"])
    assert sheet.dim == 3 and sheet.ids == ["a", "f18", "f26", "f36"]
    assert sheet.original_path("a") == str(tmp_path / "a.ply")
    assert sheet.group_path("a", DAMAGED) == "results/damaged/a.ply"
    assert sheet.group_path("f18", DAMAGED).endswith("f18.ply")
    assert sheet.template == ""  # auto: the choose_template rule decides by consensus


@pytest.mark.parametrize(
    "rows, header, match",
    [
        (
            [("a", "nowhere.ply")] * 1 + face_rows(3),
            None,
            r"sample 'a': file .*nowhere.ply not found",
        ),
        (face_rows(3), None, "3 sample\\(s\\).*at least 4"),
        ([("f18", FACES / "f18.ply")] + face_rows(3), None, r"duplicate sample id\(s\) \['f18'\]"),
        ([("bad id", FACES / "f18.ply")] + face_rows(3)[1:] + face_rows(4)[3:], None, "bad id"),
        (
            [(s, p, "x") for s, p in face_rows(4)],
            "sample\tpath\tcolour",
            r"unknown column\(s\) \['colour'\]",
        ),
        (face_rows(3) + [("b1", BUTTERFLIES / "butterfly-1.gif")], None, "mixes 2D and 3D"),
        (
            face_rows(3) + [("t", ROOT / "pyproject.toml")],
            None,
            "sample 't'.*unknown format '.toml'",
        ),
    ],
)
def test_bad_sheets_fail_with_a_named_problem(tmp_path, rows, header, match):
    path = write_sheet(tmp_path, rows, header or "sample\tpath")
    with pytest.raises(SheetError, match=match):
        SampleSheet.from_tsv(path, schema=SCHEMA)


def test_unknown_template_and_damage_ids(tmp_path):
    path = write_sheet(tmp_path, face_rows(4))
    with pytest.raises(SheetError, match="template: 'zz'"):
        SampleSheet.from_tsv(path, schema=SCHEMA, template="zz")
    with pytest.raises(SheetError, match=r"damage.samples: \['zz'\]"):
        SampleSheet.from_tsv(path, schema=SCHEMA, damaged=["zz"])
    with pytest.raises(SheetError, match="file not found"):
        SampleSheet.from_tsv(tmp_path / "none.tsv")


def test_point_cloud_template_in_a_group_of_meshes_is_rejected(tmp_path):
    from intrashape.io import read_shape, write_mesh

    cloud = tmp_path / "cloud.ply"
    write_mesh(cloud, read_shape(FACES / "f18.ply").points[::2])
    path = write_sheet(tmp_path, [("cloud", cloud)] + face_rows(4))
    with pytest.raises(SheetError, match=r"template 'cloud'.*no faces.*holds meshes"):
        SampleSheet.from_tsv(path, schema=SCHEMA, template="cloud")
    # a group of point clouds may have a point-cloud template
    clouds = []
    for k, (_, mesh) in enumerate(face_rows(4)):
        out = tmp_path / f"c{k}.xyz"
        out.write_text("\n".join(" ".join(map(str, p)) for p in read_shape(mesh).points))
        clouds.append((f"c{k}", out))
    sheet = SampleSheet.from_tsv(write_sheet(tmp_path, clouds), schema=SCHEMA, template="c0")
    assert sheet.template == "c0"


def test_landmark_column_is_resolved_and_checked(tmp_path):
    from intrashape.io import ShapeError, read_landmarks

    marks = tmp_path / "a.csv"
    marks.write_text("x,y,z\n0,0,0\n1,0,0\n0,1,0\n0,0,1\n")
    rows = [(s, p, "a.csv") for s, p in face_rows(4)]
    sheet = SampleSheet.from_tsv(
        write_sheet(tmp_path, rows, "sample\tpath\tlandmarks"), schema=SCHEMA
    )
    assert sheet.landmarks("f18") == str(marks)
    assert read_landmarks(marks, 3).shape == (4, 3)
    rows[1] = (rows[1][0], rows[1][1], "gone.csv")
    with pytest.raises(SheetError, match=r"sample 'f26': landmark file .*gone.csv not found"):
        SampleSheet.from_tsv(write_sheet(tmp_path, rows, "sample\tpath\tlandmarks"))
    marks.write_text("x,y\n0,0\n1,0\n0,1\n")
    with pytest.raises(ShapeError, match="header x,y,z"):
        read_landmarks(marks, 3)
    marks.write_text("x,y,z\n0,0,nan\n1,0,0\n0,1,0\n0,0,1\n")
    with pytest.raises(ShapeError, match="NaN"):
        read_landmarks(marks, 3)


@pytest.mark.parametrize("mode, fmt", [("cut", "csv"), ("smooth", "png"), ("plane", "png")])
def test_2d_damaged_copy_format_follows_the_damage_mode(tmp_path, mode, fmt):
    rows = [(f"b{k}", str(BUTTERFLIES / f"butterfly-{k}.gif")) for k in range(1, 5)]
    sheet = SampleSheet.from_tsv(
        write_sheet(tmp_path, rows), schema=SCHEMA, damaged=["b2"], damage_mode=mode
    )
    # a cut leaves a gap in the outline, which only an ordered contour can hold
    assert sheet.group_path("b2", DAMAGED) == f"results/damaged/b2.{fmt}"
    assert sheet.group_path("b1", DAMAGED) == str(BUTTERFLIES / "butterfly-1.gif")
