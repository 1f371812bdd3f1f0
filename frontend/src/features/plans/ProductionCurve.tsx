import type { EChartsCoreOption } from "echarts/core";
import { useMemo } from "react";
import { EChart } from "../../components/EChart";
import { productionCurve } from "../../lib/gantt";

/** Tonnes delivered through the shift against the goals' total. */
export function ProductionCurve({ cycles, goal_t, shift_h }: { cycles: { end_s: number; tonnes: number }[]; goal_t: number; shift_h: number }) {
  const points = useMemo(() => productionCurve(cycles), [cycles]);
  const option = useMemo(
    (): EChartsCoreOption => ({
      animation: false,
      tooltip: { trigger: "axis" },
      grid: { left: 70, right: 30, top: 20, bottom: 40 },
      xAxis: { type: "value", min: 0, max: shift_h, name: "hours into the shift", nameLocation: "middle", nameGap: 26 },
      yAxis: { type: "value", name: "t delivered", max: (extent: { max: number }) => Math.max(extent.max, goal_t) * 1.05 },
      series: [
        {
          type: "line",
          step: "end",
          showSymbol: false,
          data: points,
          markLine: {
            symbol: "none",
            label: { formatter: `goal ${Math.round(goal_t).toLocaleString("en-GB")} t` },
            lineStyle: { color: "#a4000f", type: "dashed" },
            data: [{ yAxis: goal_t }],
          },
        },
      ],
    }),
    [points, goal_t, shift_h],
  );
  return <EChart option={option} height_px={260} label="Production through the shift against the goal" testId="production-curve" />;
}
