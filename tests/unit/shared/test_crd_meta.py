"""The checkpoint's typed metadata: the stored JSON decodes into it and encodes back unchanged."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import pytest

from shared.config.crd import CrdDataConfig, CrdNetConfig, CrdTrainConfig
from shared.crd_checkpoint import (
    META_KEY,
    Checkpoint,
    CheckpointError,
    decode_meta,
    encode_meta,
    load_checkpoint,
    random_checkpoint,
    save_checkpoint,
)
from shared.crd_meta import (
    DataConfigRecord,
    EnsembleMeta,
    NetSpec,
    NetworkMeta,
    TrainConfigRecord,
    TrainResult,
    trained_config,
)
from tests.unit.crd_helpers import stack

SHIPPED = Path(__file__).resolve().parents[3] / "models" / "crd_default.npz"
#: Fields the config gained after this feature layout's first models: absent in theirs.
LATER_DATA = ("nominal_contacts", "fallen", "max_tick_gap")
LATER_TRAIN = (
    "keep",
    "target_scale",
    "swing_jacobian_weight",
    "swing_jacobian_delta_n",
    "frozen_trunk_layers",
)


def _stored_text(path: Path) -> bytes:
    with np.load(path, allow_pickle=False) as z:
        return bytes(z[META_KEY].tobytes())


def _checkpoint(meta: Any, members: tuple[NetworkMeta, ...]) -> Checkpoint:
    return Checkpoint({}, meta, tuple(Checkpoint({}, m) for m in members))


def test_the_shipped_metadata_encodes_back_key_for_key() -> None:
    text = _stored_text(SHIPPED)
    meta, members = decode_meta(text)
    assert isinstance(meta, EnsembleMeta) and len(members) == 4
    again = encode_meta(_checkpoint(meta, members))
    assert json.loads(again) == json.loads(text)
    assert again == text  # byte for byte: same keys, order, indent and float text
    # and it is what the consumers read
    ckpt = load_checkpoint(SHIPPED)
    assert isinstance(ckpt.meta, EnsembleMeta)
    assert ckpt.meta == meta and tuple(m.meta for m in ckpt.members) == members
    assert ckpt.model_id == "ens4-a97a66f8-7fc7ef" and ckpt.meta.nominal
    assert ckpt.meta.nominal.rotor_drag is True
    assert ckpt.meta.config.data.moment_reference == "support"
    assert ckpt.meta.mpc and ckpt.meta.mpc.trust_z == (6.38284010610241, 12.76568021220482)
    assert [len(r) for r in (meta.data.split.train, meta.data.split.val)] == [88, 20]


def test_a_document_from_before_the_later_fields_stays_without_them() -> None:
    """A model trained before a field existed decodes with it UNSET and is written back
    without it: a loaded file is saved as it was."""
    doc = json.loads(_stored_text(SHIPPED))
    member = doc["ensemble"][0]
    for name in LATER_DATA:
        del member["config"]["data"][name]
    for name in LATER_TRAIN:
        del member["config"]["train"][name]
    for name in ("mpc", "test_metrics"):
        del member[name]
    text = json.dumps(doc).encode()
    meta, members = decode_meta(text)
    old = members[0]
    assert old.config and not old.config.data.nominal_contacts and not old.mpc
    assert not old.config.train.swing_jacobian_weight and old.config.train.ema_decay == 0.999
    assert json.loads(encode_meta(_checkpoint(meta, members))) == doc


def test_an_untrained_checkpoint_has_only_format_id_and_net(tmp_path: Path) -> None:
    save_checkpoint(tmp_path / "m.npz", random_checkpoint(hidden=(8, 4), seed=2))
    assert json.loads(_stored_text(tmp_path / "m.npz")) == {
        "format": "thrustwalk-crd",
        "format_version": 1,
        "feature_layout_version": 2,
        "model_id": "random-shared-s2",
        "net": {"hidden": [8, 4], "sharing": "shared"},
    }
    back = load_checkpoint(tmp_path / "m.npz")
    assert back.meta == NetworkMeta(
        model_id="random-shared-s2", net=NetSpec(hidden=(8, 4), sharing="shared")
    )


def _bad(doc: dict[str, Any], match: str) -> None:
    with pytest.raises(CheckpointError, match=match):
        decode_meta(json.dumps(doc).encode(), "m.npz")


def test_a_bad_field_is_named_by_its_path() -> None:
    doc = json.loads(_stored_text(SHIPPED))
    doc["ensemble"][1]["net"]["hidden"][0] = "64"
    _bad(
        doc,
        r"m\.npz: bad metadata: Expected `int`, got `str` - at `\$\.ensemble\[1\]\.net\.hidden\[0\]`",
    )
    doc = json.loads(_stored_text(SHIPPED))
    doc["mpc"]["trust_z"] = [6.4]
    _bad(doc, r"Expected `array` of length 2, got 1 - at `\$\.mpc\.trust_z`")
    doc = json.loads(_stored_text(SHIPPED))
    del doc["data"]["split"]
    _bad(doc, r"missing required field `split` - at `\$\.data`")
    doc = json.loads(_stored_text(SHIPPED))
    doc["config"]["data"]["moment_reference"] = "hip"
    _bad(doc, r"Invalid enum value 'hip' - at `\$\.config\.data\.moment_reference`")
    untrained = json.loads(encode_meta(random_checkpoint()))
    _bad(
        untrained | {"net": {"sharing": "shared"}},
        r"missing required field `hidden` - at `\$\.net`",
    )


def test_the_format_is_checked_before_the_rest() -> None:
    """Another format or feature layout says so, whatever its other fields hold."""
    doc = json.loads(_stored_text(SHIPPED))
    doc["net"] = "not a net"
    _bad(doc | {"format_version": 2}, r"format 'thrustwalk-crd' v2, this code reads")
    doc["ensemble"][2]["feature_layout_version"] = 1
    _bad(doc, r"m\.npz member 2: trained with feature layout v1")
    _bad({"model_id": "x"}, r"format None vNone")
    _bad(doc | {"ensemble": []}, r"'ensemble' must be a non-empty list")


def test_a_nan_loss_is_stored_and_read_back() -> None:
    """``json.dumps`` writes a diverged epoch's NaN loss as ``NaN``; loading reads it."""
    ckpt = random_checkpoint()
    result = TrainResult(best_epoch=1, best_val_loss=math.nan, epochs_run=1, stopped_early=False)
    ckpt.meta = msgspec.structs.replace(
        ckpt.meta, result=result, history=({"epoch": 1.0, "val_total": math.inf},)
    )
    text = encode_meta(ckpt)
    assert b"NaN" in text and b"Infinity" in text
    meta, _ = decode_meta(text)
    assert isinstance(meta, NetworkMeta) and meta.result and meta.history
    assert math.isnan(meta.result.best_val_loss) and meta.history[0]["val_total"] == math.inf


def test_an_ensemble_has_ensemble_metadata_and_a_network_network_metadata() -> None:
    network = random_checkpoint()
    with pytest.raises(CheckpointError, match="an ensemble with NetworkMeta metadata"):
        encode_meta(Checkpoint({}, network.meta, (network,)))
    ensemble, _ = decode_meta(_stored_text(SHIPPED))
    with pytest.raises(CheckpointError, match="a single network with EnsembleMeta metadata"):
        encode_meta(Checkpoint(network.arrays, ensemble))


@pytest.mark.parametrize(
    ("record", "config"),
    [
        (NetSpec, CrdNetConfig),
        (TrainConfigRecord, CrdTrainConfig),
        (DataConfigRecord, CrdDataConfig),
    ],
)
def test_the_config_records_have_every_config_field(
    record: type[msgspec.Struct], config: type[msgspec.Struct]
) -> None:
    """A field added to a crd config section needs its record field, or training would not
    store it (decoding ignores unknown keys)."""
    assert set(record.__struct_fields__) == set(config.__struct_fields__)


def test_the_trained_config_is_the_config_key_for_key() -> None:
    crd = stack().crd
    stored = msgspec.to_builtins(trained_config(crd))
    assert stored == {
        name: msgspec.to_builtins(getattr(crd, name)) for name in ("net", "train", "data")
    }
