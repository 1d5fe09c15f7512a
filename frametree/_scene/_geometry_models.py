"""The models of a scene frame's ``geometry:`` and ``inertial:`` (see ``_geometry`` for the
vocabulary). They build on ``_models``' pose keys, and ``FrameModel`` holds them."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic_core import PydanticCustomError

from .._geometry import SHAPES
from ._models import (MULTI_ERROR, Name, Number, Vec3, _collect, _frame_forms_schema, _Pose, _pose_problems,
                      _problem, _Strict)

__all__ = ["GeometryModel", "InertialModel", "validated_geometry"]

Length = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
Color = Annotated[list[Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, le=1)]],
                  Field(min_length=3, max_length=4)]


class CylinderModel(_Strict):
    """``cylinder:``: about the geometry's z axis, centred on its origin."""

    radius: Length = Field(description="Radius, in units.length.")
    length: Length = Field(description="Length along z, in units.length.")


class SphereModel(_Strict):
    """``sphere:``: centred on the geometry's origin."""

    radius: Length = Field(description="Radius, in units.length.")


class MeshModel(_Strict):
    """``mesh:``: a mesh file (STL, OBJ, DAE, glTF, ...) and its scale."""

    file: Name = Field(description="The mesh file, relative to this one (or a URI such as package://).")
    scale: Number | Vec3 = Field(1.0, description="From the mesh file's units to units.length: one number or "
                                 "[sx, sy, sz], none 0 (a negative one mirrors).")

    @field_validator("scale")
    @classmethod
    def _not_zero(cls, scale: Any) -> Any:
        if any(v == 0 for v in (scale if isinstance(scale, list) else [scale])):
            raise PydanticCustomError("geometry", "expected numbers other than 0 (a scale of 0 flattens "
                                      "the mesh), got {scale}", {"scale": scale})
        return scale


class MaterialModel(_Strict):
    """``material:``: how a visual looks."""

    name: Name = Field(None, description="The material's name (URDF's materials are named).")  # type: ignore[assignment]
    color: Color = Field(None, description="[r, g, b] or [r, g, b, a], each 0..1.")  # type: ignore[arg-type]
    texture: Name = Field(None, description="An image file, relative to this one.")  # type: ignore[assignment]


def _one_shape_schema(schema: dict[str, Any]) -> None:
    _frame_forms_schema(schema)
    schema["oneOf"] = [{"required": [shape]} for shape in SHAPES]
    schema["allOf"] = [*schema.get("allOf", []), {"not": {"required": ["color", "material"]}}]


class GeometryModel(_Pose):
    """One shape (exactly one of box, cylinder, sphere, mesh), posed in its frame."""

    model_config = ConfigDict(json_schema_extra=_one_shape_schema)

    box: Annotated[list[Length], Field(min_length=3, max_length=3)] = Field(
        None, description="[x, y, z]: the edge lengths, in units.length, centred on the origin.")  # type: ignore[arg-type]
    cylinder: CylinderModel = Field(None, description="{radius, length}.")  # type: ignore[assignment]
    sphere: SphereModel = Field(None, description="{radius}.")  # type: ignore[assignment]
    mesh: MeshModel = Field(None, description="{file, scale}.")  # type: ignore[assignment]
    role: Literal["visual", "collision"] = Field(
        "visual", description="visual (seen; the default) or collision (collided with).")
    name: Name = Field(None, description="The geometry's name, as URDF's visual name.")  # type: ignore[assignment]
    color: Color = Field(None, description="[r, g, b] or [r, g, b, a], each 0..1 (or give material).")  # type: ignore[arg-type]
    material: MaterialModel = Field(None, description="The whole material: name, color, texture.")  # type: ignore[assignment]

    @model_validator(mode="wrap")
    @classmethod
    def _one_shape(cls, data: Any, handler: Any) -> Any:
        problems: list[dict[str, Any]] = []
        if isinstance(data, dict):
            shapes = [k for k in SHAPES if k in data]
            unknown = not shapes and not data.keys() <= cls.model_fields.keys()  # (said where it is)
            if len(shapes) != 1 and not unknown:
                got = "keys " + ", ".join(map(repr, data)) if data else "{}"
                problems.append(_problem((), "geometry", f"expected one shape (box, cylinder, sphere or mesh), got "
                                         + (" and ".join(map(repr, shapes)) if shapes else got)))
            if "color" in data and "material" in data:
                problems.append(_problem(("color",), "geometry", "cannot go with 'material' (expected color, or "
                                         "material: {name, color, texture}, not both)"))
            problems += _pose_problems(data)
        return _collect(data, handler, problems)

    @property
    def shape(self) -> str:
        return next(k for k in SHAPES if getattr(self, k) is not None)


class InertiaModel(_Strict):
    """``inertia:``: the tensor about the centre of mass, as URDF writes it (missing terms 0)."""

    ixx: Number = 0.0
    ixy: Number = 0.0
    ixz: Number = 0.0
    iyy: Number = 0.0
    iyz: Number = 0.0
    izz: Number = 0.0


class InertialModel(_Pose):
    """``inertial:``: mass, inertia, and the centre of mass (the pose keys, in the frame)."""

    mass: Length = Field(description="In kilograms (or the unit the inertia is in).")
    inertia: InertiaModel = Field(default_factory=InertiaModel, description="ixx, ixy, ixz, iyy, iyz, izz.")

    @model_validator(mode="wrap")
    @classmethod
    def _one_pose(cls, data: Any, handler: Any) -> Any:
        return _collect(data, handler, _pose_problems(data) if isinstance(data, dict) else [])


def validated_geometry(value: Any) -> GeometryModel | list[GeometryModel] | None:
    """A frame's ``geometry:`` (one mapping or a list of them) validated, each problem at its
    own place inside it (one ``frametree_problems`` bundle), not once per way it could be read."""
    if value is None:
        return None
    items = value if isinstance(value, list) else [value]
    out, problems = [], []
    for k, item in enumerate(items):
        try:
            out.append(GeometryModel.model_validate(item))
        except ValidationError as exc:
            at = (k,) if isinstance(value, list) else ()
            problems += [{"loc": (*at, *e["loc"]), "type": e["type"], "msg": e["msg"], "input": e.get("input"),
                          "ctx": e.get("ctx")} for e in exc.errors()]
    if problems:
        raise PydanticCustomError(MULTI_ERROR, "{count} problems", {"count": len(problems), "problems": problems})
    return out if isinstance(value, list) else out[0]
