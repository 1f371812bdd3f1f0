// One ECharts instance in a div, with only the parts the dashboard uses registered (tree-shaken).
import { CustomChart, LineChart } from "echarts/charts";
import {
  AxisPointerComponent,
  DataZoomComponent,
  GridComponent,
  LegendComponent,
  MarkLineComponent,
  TitleComponent,
  TooltipComponent,
} from "echarts/components";
import { type ECharts, type EChartsCoreOption, init, use } from "echarts/core";
import { CanvasRenderer } from "echarts/renderers";
import { type ReactNode, useEffect, useRef } from "react";

use([
  LineChart,
  CustomChart,
  GridComponent,
  TooltipComponent,
  AxisPointerComponent,
  DataZoomComponent,
  LegendComponent,
  MarkLineComponent,
  TitleComponent,
  CanvasRenderer,
]);

export function EChart({
  option,
  height_px,
  label,
  testId,
  onRendered,
  onChart,
  children,
}: {
  option: EChartsCoreOption;
  // The instance, once made (and null when it goes): for overlays that need its pixel mapping.
  onChart?: (chart: ECharts | null) => void;
  // Drawn over the chart (position: absolute inside it).
  children?: ReactNode;
  height_px: number;
  label: string;
  testId?: string;
  onRendered?: () => void;
}) {
  const box = useRef<HTMLDivElement>(null);
  const chart = useRef<ReturnType<typeof init> | null>(null);

  useEffect(() => {
    if (!box.current) return;
    const instance = init(box.current, undefined, { renderer: "canvas" });
    chart.current = instance;
    onChart?.(instance);
    const observer = new ResizeObserver(() => instance.resize());
    observer.observe(box.current);
    return () => {
      observer.disconnect();
      instance.dispose();
      chart.current = null;
      onChart?.(null);
    };
  }, []);

  useEffect(() => {
    const instance = chart.current;
    if (!instance) return;
    instance.setOption(option, { notMerge: true });
    if (!onRendered) return;
    const rendered = () => onRendered();
    instance.on("finished", rendered);
    return () => {
      instance.off("finished", rendered);
    };
  }, [option, onRendered]);

  return (
    <div className="chart-box" style={{ height: height_px }}>
      <div ref={box} className="chart" style={{ height: height_px }} role="img" aria-label={label} data-testid={testId} />
      {children}
    </div>
  );
}
