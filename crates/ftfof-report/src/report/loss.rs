//! Section "Training loss curves".

use super::*;

pub(super) fn loss_curves(run: &Run<'_>) -> String {
    let mut s = para(
        "Training and validation loss per epoch (losses on normalised targets, from the \
         models' loss.csv). DILATE and MSE are on different scales, so each pair has its own figure.",
    );
    s.push_str("<div class=\"figs\">\n");
    let mut notes = String::new();
    for (dir, label) in [("models", "DILATE"), ("models-mse", "MSE")] {
        let mut chart = Chart::new(
            format!("{label} training ({dir}/)"),
            Axis::new("epoch", "").integer(),
            Axis::new("loss", ""),
        )
        .size(580.0, 340.0);
        for (stem, target, color, val_color) in [
            (DETACHMENT_STEM, "F_d", "#1f77b4", "#0b3a5e"),
            (PREPRESSURE_STEM, "F_p", "#2ca02c", "#14561a"),
        ] {
            let loss_csv = loss_csv_file_name(stem);
            match read_csv(run.dir, &format!("{dir}/{loss_csv}")) {
                Ok((h, rows)) => {
                    let (Some(ep), Some(tr), Some(va)) = (
                        column(&h, &rows, "epoch"),
                        column(&h, &rows, "train_loss"),
                        column(&h, &rows, "val_loss"),
                    ) else {
                        notes.push_str(&na(&format!(
                            "{dir}/{loss_csv} lacks the epoch, train_loss or val_loss column"
                        )));
                        continue;
                    };
                    chart = chart
                        .series(
                            Series::line(
                                format!("{target} train"),
                                ep.iter().copied().zip(tr).collect(),
                            )
                            .color(color)
                            .mark(Mark::LinePoints)
                            .width(1.5),
                        )
                        .series(
                            Series::line(
                                format!("{target} validation"),
                                ep.iter().copied().zip(va).collect(),
                            )
                            .color(val_color)
                            .dashed()
                            .width(2.2),
                        );
                }
                Err(e) => notes.push_str(&na(&e.to_string())),
            }
        }
        if !chart.series.is_empty() {
            s.push_str(&chart_or_na(
                line_chart(&chart),
                "Solid with markers: training loss; dashed, darker and drawn on top: validation loss.",
            ));
        }
    }
    s.push_str("</div>\n");
    s + &notes
}
