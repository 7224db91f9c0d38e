"""Tiny randomly initialized ZoeDepth, Grounding DINO and SAM saved as a local weights folder, so the
`models` backend's loading, pre- and post-processing and output contracts run for real in tests."""
from __future__ import annotations

import pathlib


def write_tiny_weights(root: pathlib.Path, words) -> pathlib.Path:
    import torch
    from transformers import (BeitConfig, BertConfig, BertTokenizerFast, GroundingDinoConfig,
                              GroundingDinoForObjectDetection, GroundingDinoProcessor, SamConfig,
                              SamMaskDecoderConfig, SamModel, SamProcessor, SamPromptEncoderConfig,
                              SamVisionConfig, SwinConfig, ZoeDepthConfig, ZoeDepthForDepthEstimation)
    from transformers.models.grounding_dino.image_processing_pil_grounding_dino import GroundingDinoImageProcessorPil
    from transformers.models.sam.image_processing_pil_sam import SamImageProcessorPil
    from transformers.models.zoedepth.image_processing_pil_zoedepth import ZoeDepthImageProcessorPil

    torch.manual_seed(0)
    root = pathlib.Path(root)
    beit = BeitConfig(image_size=64, patch_size=16, hidden_size=32, num_hidden_layers=4, num_attention_heads=2,
                      intermediate_size=37, out_features=["stage1", "stage2", "stage3", "stage4"],
                      reshape_hidden_states=False, add_fpn=False, use_auxiliary_head=False)
    zoe = ZoeDepthConfig(backbone_config=beit, neck_hidden_sizes=[8, 8, 8, 8], fusion_hidden_size=16,
                         bottleneck_features=16, num_attractors=[4, 4, 2, 1], bin_embedding_dim=16,
                         num_relative_features=8, bin_configurations=[{"n_bins": 16, "min_depth": 0.05, "max_depth": 5.0}])
    ZoeDepthForDepthEstimation(zoe).save_pretrained(root / "zoedepth")
    ZoeDepthImageProcessorPil(size={"height": 64, "width": 64}, keep_aspect_ratio=False, ensure_multiple_of=16,
                              do_pad=True).save_pretrained(root / "zoedepth")

    vocab = ["[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]", "."] + list(words)
    tok = BertTokenizerFast(vocab={w: i for i, w in enumerate(vocab)})
    swin = SwinConfig(image_size=64, patch_size=4, embed_dim=8, depths=[1, 1, 1, 1], num_heads=[1, 1, 1, 1],
                      window_size=4, out_features=["stage2", "stage3", "stage4"])
    text = BertConfig(vocab_size=len(vocab), hidden_size=32, num_hidden_layers=1, num_attention_heads=2,
                      intermediate_size=32, max_position_embeddings=64)
    dino = GroundingDinoConfig(backbone_config=swin, text_config=text, d_model=32, encoder_layers=1, decoder_layers=2,
                               num_queries=8, encoder_ffn_dim=32, decoder_ffn_dim=32, encoder_attention_heads=2,
                               decoder_attention_heads=2, num_feature_levels=3, max_text_len=32, encoder_n_points=2,
                               decoder_n_points=2)
    GroundingDinoForObjectDetection(dino).save_pretrained(root / "grounding_dino")
    GroundingDinoProcessor(image_processor=GroundingDinoImageProcessorPil(size={"shortest_edge": 64, "longest_edge": 96}),
                           tokenizer=tok).save_pretrained(root / "grounding_dino")

    vision = SamVisionConfig(hidden_size=32, num_hidden_layers=2, num_attention_heads=2, image_size=64, patch_size=8,
                             output_channels=16, global_attn_indexes=[1], mlp_dim=32, window_size=4, num_pos_feats=8)
    sam = SamConfig(vision_config=vision,
                    prompt_encoder_config=SamPromptEncoderConfig(hidden_size=16, image_size=64, patch_size=8, mask_input_channels=4),
                    mask_decoder_config=SamMaskDecoderConfig(hidden_size=16, num_hidden_layers=2, num_attention_heads=2,
                                                             mlp_dim=32, iou_head_hidden_dim=16))
    SamModel(sam).save_pretrained(root / "sam")
    SamProcessor(image_processor=SamImageProcessorPil(size={"longest_edge": 64}, pad_size={"height": 64, "width": 64},
                                                      mask_size={"longest_edge": 16},
                                                      mask_pad_size={"height": 16, "width": 16})).save_pretrained(root / "sam")
    return root
